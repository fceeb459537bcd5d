#include "support_options.h"

#include <pss/common/detail/util.h>
#include <pss/common/weight_kernels.h>

#include <pcl/console/print.h>

#include <algorithm>
#include <vector>

namespace pss {
namespace tools {

using pcl::console::print_info;
using pcl::console::print_value;

void SurfaceSettings::addTo(OptionParser& parser, bool signed_normals) {
  parser.flag("-no_off_center", [this] { surface.off_center_limit = false; });
  parser.value("-radius", [this](const std::string& a, const std::string& v) { radius = parsePositive(a, v); });
  parser.value("-k", [this](const std::string& a, const std::string& v) {
    k = parseIntAtLeast(a, v, 3);
    k_given = true;
  });
  parser.value("-radius_scale",
               [this](const std::string& a, const std::string& v) { support.radius_scale = parsePositive(a, v); });
  parser.value("-normals", [this, signed_normals](const std::string& a, const std::string& v) {
    surface.normal_method = parseName(a, v, pss::normalMethodFromString);
    if (signed_normals && surface.normal_method == pss::NormalMethod::Covariance)
      throw UsageError("option -normals: covariance has no consistent sign; marching cubes needs auto, normals or oriented");
  });
  parser.value("-kernel", [this](const std::string& a, const std::string& v) {
    surface.kernel = parseName(a, v, pss::kernelFromString);
  });
  parser.value("-eps", [this](const std::string& a, const std::string& v) {
    surface.off_center_epsilon = parseDouble(a, v);
    if (!(surface.off_center_epsilon >= 0.0 && surface.off_center_epsilon < 1.0))
      throw UsageError("option -eps: " + v + " must be in [0, 1)");
  });
  parser.value("-min_neighbors", [this](const std::string& a, const std::string& v) {
    surface.min_neighbors = parseIntAtLeast(a, v, 1);
  });
  parser.value("-threads", [this](const std::string& a, const std::string& v) { threads = parseIntAtLeast(a, v, 1); });
}

void SurfaceSettings::check() const {
  if (radius > 0.0 && k_given) throw UsageError("options -radius and -k exclude each other");
}

int SurfaceSettings::threadCount() const { return pss::detail::threadCount(threads); }

bool SurfaceSettings::needsInputNormals() const {
  return surface.normal_method == pss::NormalMethod::InputNormals ||
         surface.normal_method == pss::NormalMethod::OrientedAverage;
}

void SurfaceSettings::checkNormals(const pss::io::CloudFields& fields, const std::string& input) const {
  if (needsInputNormals() && !fields.has_normals)
    throw pss::InvalidInputError(std::string("option -normals ") + toString(surface.normal_method) +
                                 " needs input normals but '" + input + "' has no normal_x normal_y normal_z fields");
}

void SurfaceSettings::printInputSupport(const char* type_name, bool own, bool ellipsoids) const {
  print_info("Input as ");
  print_value("%s", type_name);
  print_info(", support: ");
  if (radius > 0.0) {
    print_info("global radius ");
    print_value("%g", radius);
  } else if (own) {
    print_value("the file's own %s", ellipsoids ? "ellipsoids" : "radii");
  } else if (select_scale && !k_given) {
    print_info("per-point radii ");
    print_value("chosen from the data");
    print_info(" (noise against curvature)");
  } else {
    print_info("per-point radii ");
    print_value("%g", support.radius_scale);
    print_info(" x distance to neighbour ");
    print_value("%d", k);
  }
}

void SurfaceSettings::printChosenRadii(const double* radii, std::size_t n) {
  if (n == 0) return;
  std::vector<double> r(radii, radii + n);
  std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
  const double med = r[r.size() / 2];
  const auto mm = std::minmax_element(r.begin(), r.end());
  print_info("Support radii chosen from the data: median ");
  print_value("%g", med);
  print_info(", range [");
  print_value("%g", *mm.first);
  print_info(", ");
  print_value("%g", *mm.second);
  print_info("]\n");
}

void printSupportHelp(const SurfaceHelp& help) {
  const pss::SupportOptions d;
  print_info("    -radius R        = global support radius h (eq. 8.1)\n");
  print_info("    -k K             = per-point radii h_i = S x distance to the K-th neighbour (eq. 8.5), K >= 3");
  if (help.k_default_inline) {
    print_info(" (default: ");
    print_value("%d", kDefaultK);
    print_info(")");
  }
  print_info("\n    -radius_scale S  = the factor S of -k (default: ");
  print_value("%g", d.radius_scale);
  print_info(")\n");
  if (help.k_default_inline) return;
  print_info("                       support without -radius or -k: the file's own radius/ellipsoid fields\n");
  if (help.select_scale) {
    print_info("                       when present, else per-point radii chosen from the data: for each\n"
               "                       sample the radius that balances the noise (estimated from a local\n"
               "                       quadric fit) against the curvature bias (math.md 2b), between ");
    print_value("%g", d.scale.min_scale);
    print_info(" x the\n                       distance to the ");
    print_value("%d", d.scale.min_neighbors);
    print_info("th and ");
    print_value("%g", d.scale.max_scale);
    print_info(" x that to the ");
    print_value("%d", d.scale.neighbors);
    print_info("th neighbour (median and range\n                       reported)\n");
    return;
  }
  print_info("                       when present, else -k ");
  print_value("%d", kDefaultK);
  print_info(" -radius_scale ");
  print_value("%g", d.radius_scale);
  print_info("\n");
}

void printNormalsHelp(const SurfaceHelp& help) {
  print_info("    -normals N       = %s (default: ",
             help.signed_normals ? "auto | normals | oriented" : "auto | covariance | normals | oriented");
  print_value("%s", toString(pss::SurfaceOptions().normal_method));
  print_info("%s)\n", help.normals_note);
}

void printKernelHelp(const SurfaceHelp& help) {
  const pss::SurfaceOptions d;
  print_info("    -kernel K        = poly4 | wendland | gaussian (default: ");
  print_value("%s", toString(d.kernel));
  print_info(")\n    -eps E           = %s (default: ", help.eps_text);
  print_value("%g", d.off_center_epsilon);
  print_info(")\n    -no_off_center   = do not apply the off-center limit (eq. 8.10)\n");
  print_info("    -min_neighbors N = fewer samples in support: outside the domain, N >= 1 (default: ");
  print_value("1");
  print_info(" for\n                       ellipsoids with normals, their union (T8 8.2), else ");
  print_value("4");
  print_info(")\n");
}

void addProjectionOptions(OptionParser& parser, ProjectionOptions& projection) {
  parser.value("-operator", [&projection](const std::string& a, const std::string& v) {
    projection.method = parseName(a, v, projectionOperatorFromString);
  });
  parser.value("-max_iterations", [&projection](const std::string& a, const std::string& v) {
    projection.max_iterations = parseIntAtLeast(a, v, 1);
  });
  parser.value("-tolerance", [&projection](const std::string& a, const std::string& v) {
    projection.tolerance = parsePositive(a, v);
  });
}

}  // namespace tools
}  // namespace pss
