#pragma once
// The support and surface options every surface tool shares (app layer only):
//   -radius R  -k K  -radius_scale S  -normals N  -kernel K  -eps E  -no_off_center  -threads N
// parsed once, printed once in the help with the defaults of the library's own option structs
// (pss::SupportOptions, pss::SurfaceOptions), and turned into a pss::SupportSetup or the
// radius / k of a PCL adapter. A tool adds them to its OptionParser:
//
//   pss::tools::SurfaceSettings surface;
//   OptionParser parser(kTool);
//   surface.addTo(parser);                  // + the tool's own options
//   const auto files = parser.parse(argc, argv, help);
//   surface.check();                        // -radius and -k exclude each other
//   ...
//   const pss::SurfaceSamples samples = surface.samples(cloud, input);  // or surface.configure(adapter)
#include "tool_support.h"

#include <pss/common/exceptions.h>
#include <pss/io/cloud_io.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/support_setup.h>

#include <pcl/point_cloud.h>

#include <cmath>
#include <string>

namespace pss {
namespace tools {

/** The k of the tools that do not choose radii from the data (SurfaceSettings::select_scale
 *  false) when the input has no supports of its own and neither -radius nor -k is given. */
constexpr int kDefaultK = 16;

/** The wording of the help lines that differs between the tools; defaults for new tools. */
struct SurfaceHelp {
  bool k_default_inline = false;  ///< the default k on the -k line (else a note after -radius_scale)
  bool select_scale = true;       ///< the default support is chosen from the data (else -k kDefaultK)
  bool signed_normals = false;    ///< -normals without covariance (tools that need a signed f)
  const char* normals_note = "";  ///< printed after the default of -normals
  const char* eps_text = "off-center limit: a point is valid iff ||c'(x)|| < 1 - E, 0 <= E < 1";
};

/** -radius -k -radius_scale -normals -kernel -eps -no_off_center -threads. */
struct SurfaceSettings {
  double radius = 0.0;         ///< -radius: > 0 a global support radius
  int k = kDefaultK;           ///< -k (or the default)
  bool k_given = false;        ///< -k was on the command line
  pss::SupportOptions support;  ///< -radius_scale
  pss::SurfaceOptions surface;  ///< -kernel, -normals, -eps, -no_off_center
  int threads = 0;             ///< -threads, 0 = all (OMP_NUM_THREADS honoured)
  /** Without -radius, -k or own supports: radii chosen from the data (pss::selectScales, the
   *  default of pss_project, pss_mesh and pss_render); false: -k kDefaultK. */
  bool select_scale = true;

  /** Adds the options to \a parser; \a signed_normals refuses -normals covariance. */
  void addTo(OptionParser& parser, bool signed_normals = false);
  /** The checks between the options (-radius and -k exclude each other). */
  void check() const;
  /** OpenMP threads to report: -threads or all. */
  int threadCount() const;
  /** Whether -normals asks for the input's normals (normals, oriented). */
  bool needsInputNormals() const;
  /** Refuses -normals normals / oriented for an input without normal fields. */
  void checkNormals(const pss::io::CloudFields& fields, const std::string& input) const;

  /** Whether a cloud of PointT uses its own supports: a type with supports, no -radius, no -k. */
  template <typename PointT>
  bool ownSupport() const {
    return pss::hasOwnSupport<PointT>() && !(radius > 0.0) && !k_given;
  }
  /** Whether the radii of a cloud of PointT are chosen from the data (no -radius, no -k, no
   *  own supports, select_scale). */
  template <typename PointT>
  bool selectsScale() const {
    return select_scale && !(radius > 0.0) && !k_given && !ownSupport<PointT>();
  }
  /** The library's request: -radius, else (without own supports) -k, radii chosen from the
   *  data, or the default k. */
  template <typename PointT>
  pss::SupportSetup setup() const {
    pss::SupportSetup s;
    const bool own = ownSupport<PointT>();
    if (radius > 0.0)
      s.radius = radius;
    else if (!own && !selectsScale<PointT>())
      s.k = k;
    s.options = support;
    s.options.use_point_supports = own;
    s.options.select_scale = selectsScale<PointT>();
    s.options.scale.kernel = surface.kernel;
    s.threads = threads;
    return s;
  }
  /** Sets the radius or k of a PCL adapter (PSSProjection, PSSReconstruction) as setup() does;
   *  the adapter's options take support (with use_point_supports) from setup().options. */
  template <typename PointT, typename Adapter>
  void configure(Adapter& adapter) const {
    const pss::SupportSetup s = setup<PointT>();
    if (s.radius > 0.0)
      adapter.setSearchRadius(s.radius);
    else if (s.k > 0)
      adapter.setKSearch(s.k);
  }
  /** The samples of \a cloud with the chosen supports (errors name \a input); which points
   *  were kept goes to \a extraction when given. */
  template <typename PointT>
  pss::SurfaceSamples samples(const pcl::PointCloud<PointT>& cloud, const std::string& input,
                              pss::SampleExtraction* extraction = nullptr) const {
    pss::SampleExtraction local;
    pss::SampleExtraction& ex = extraction ? *extraction : local;
    try {
      return pss::setupSupports(cloud, nullptr, setup<PointT>(), ex);
    } catch (const pcl::PCLException& e) {
      throw pss::InvalidInputError("'" + input + "': " + messageOf(e));
    }
  }
  /** Refuses a k at least the number of finite points (without own supports or -radius), or
   *  fewer points than the scale selection takes. */
  template <typename PointT>
  void checkK(std::size_t finite, const std::string& input) const {
    if (selectsScale<PointT>()) {
      if (finite >= static_cast<std::size_t>(pss::kScaleSelectionMinPoints)) return;
      throw pss::InvalidInputError("'" + input + "' has only " + std::to_string(finite) +
                                   (finite == 1 ? " finite point" : " finite points") +
                                   "; choosing the radii from the data needs at least " +
                                   std::to_string(pss::kScaleSelectionMinPoints) + " (pass -k or -radius)");
    }
    if (ownSupport<PointT>() || radius > 0.0 || static_cast<int>(finite) > k) return;
    throw pss::InvalidInputError("'" + input + "' has only " + std::to_string(finite) +
                                 (finite == 1 ? " finite point; -k " : " finite points; -k ") + std::to_string(k) +
                                 (k_given ? "" : " (the default)") + " needs at least " + std::to_string(k + 1) +
                                 " (pass a smaller -k or -radius)");
  }
  /** Prints "Input as <type>, support: <...>" (no line end). */
  void printInputSupport(const char* type_name, bool own, bool ellipsoids) const;
  /** Prints the radii chosen from the data, "Support radii chosen from the data: median <m>,
   *  range [<lo>, <hi>]" on a line of its own (stderr, as PCL's print_info). */
  static void printChosenRadii(const double* radii, std::size_t n);
};

/** The -radius, -k and -radius_scale help lines (with the support note). */
void printSupportHelp(const SurfaceHelp& help = SurfaceHelp());
/** The -normals help line. */
void printNormalsHelp(const SurfaceHelp& help = SurfaceHelp());
/** The -kernel, -eps and -no_off_center help lines. */
void printKernelHelp(const SurfaceHelp& help = SurfaceHelp());

/** Registers -operator, -max_iterations and -tolerance of a projection on \a parser. */
void addProjectionOptions(OptionParser& parser, ProjectionOptions& projection);

/** The number of points of \a cloud with finite coordinates; refuses a cloud without any. */
template <typename PointT>
std::size_t countFinite(const pcl::PointCloud<PointT>& cloud, const std::string& input) {
  std::size_t finite = 0;
  for (const PointT& p : cloud)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) ++finite;
  if (finite == 0)
    throw pss::InvalidInputError("'" + input + "' has no finite point (all " + std::to_string(cloud.size()) +
                                 " points are NaN or Inf)");
  return finite;
}

}  // namespace tools
}  // namespace pss
