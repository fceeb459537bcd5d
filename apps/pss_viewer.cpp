// pss_viewer: look at clouds and their point set surfaces (Adamson & Alexa) in a PCL
// visualizer, pcl_viewer style: the samples, their normals, their supports (discs or
// ellipsoids), the projected points coloured by mean curvature, a mesh, and the ray-cast
// surface from the current camera as the window's background; each layer toggled by a key.
// With -screenshot the chosen layers are drawn once from a fixed camera into a PNG, without
// an interactive window. This is the only translation unit that includes pcl/visualization.
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>
#include <pss/io/image_io.h>
#include <pss/display/adaptive_display.h>
#include <pss/surface/orient_normals.h>
#include <pss/surface/pinhole_camera.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/pss_projection.h>
#include <pss/surface/pss_reconstruction.h>
#include <pss/surface/ray_intersection.h>
#include <pss/surface/ray_tracing.h>

#include "camera_options.h"
#include "support_options.h"
#include "tool_support.h"

#include <pcl/console/print.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <pcl/visualization/pcl_visualizer.h>

#include <vtkActor.h>
#include <vtkActor2D.h>
#include <vtkCallbackCommand.h>
#include <vtkCamera.h>
#include <vtkCommand.h>
#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkImageMapper.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkRendererCollection.h>
#include <vtkSmartPointer.h>
#include <vtkTransform.h>

#ifdef PSS_VIEWER_HAVE_X11
#include <X11/Xlib.h>
#endif

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

using namespace pcl::console;
using pss::tools::UsageError;

namespace {

const char* const kTool = "pss_viewer";
constexpr int kDefaultPointSize = 3;
constexpr int kMaxGlyphs = 20000;  // supports drawn at most (every n-th beyond)
const double kBackground[3] = {32 / 255.0, 32 / 255.0, 40 / 255.0};
const double kBaseColour[3] = {0.85, 0.82, 0.75};

// ---------------------------------------------------------------------------------------
// Layers

enum Layer { Points, Normals, Supports, Curvature, Mesh, Surface, Quads, kLayers };
const char* const kLayerNames[kLayers] = {"points", "normals", "supports", "curvature", "mesh", "surface", "quads"};
const char* const kLayerKeys[kLayers] = {"k", "n", "b", "v", "m", "t", "a"};
const char* const kLayerText[kLayers] = {
    "the samples (points)",
    "normals (the input's, else PCA normals oriented by Hoppe's MST)",
    "supports: discs of the radii, or the ellipsoids of pss::PointEllipsoid input",
    "the points projected by pss::PSSProjection, coloured by mean curvature",
    "the mesh (-mesh file, else pss::PSSReconstruction on the spot)",
    "the ray-cast surface from the current camera, as the background (follows the camera)",
    "adaptive sampling (seed ch. 10): valid quads from the current camera, backface-culled, reused in new views"};

struct Settings {
  std::string input;  // the first input (for the out-of-memory message)
  std::vector<std::string> inputs;
  pss::tools::CameraSettings cam;
  pss::tools::SurfaceSettings support;
  std::string mesh, screenshot;
  std::string camera;  // -camera: pcl_viewer's -cam parameters or a .cam file
  std::vector<std::string> keys;  // -keys: pressed in order before the screenshot
  std::array<bool, kLayers> layers{{true, false, false, false, false, false}};
  int point_size = kDefaultPointSize;
  double normal_scale = 0;  // 0: a typical support radius
  bool verbose = false;
};

void printHelp() {
  pss::tools::SurfaceHelp help;
  print_info("Syntax is: %s input.{pcd,ply} [more inputs] [options]\n", kTool);
  print_info(
      "  Shows the inputs in a PCL visualizer with layers toggled by keys: the samples, their\n"
      "  normals, their supports, the projected points coloured by mean curvature, a mesh and the\n"
      "  ray-cast point set surface (the pss_render image of the current view, as the background).\n"
      "  The camera starts as pss_render's (orbit, sensor pose, or -from / -look_at under -up).\n"
      "  With -screenshot the chosen -layers are drawn once, without an interactive window (an X\n"
      "  server is still needed: run under xvfb-run -a without a display), and the PNG is written.\n");
  print_info("  Keys (besides pcl_viewer's own: r reset camera, j PNG snapshot, q quit, ...):\n");
  for (int l = 0; l < kLayers; ++l) print_info("    %s = %-9s : %s\n", kLayerKeys[l], kLayerNames[l], kLayerText[l]);
  print_info("    y = recompute the ray-cast surface and the quads for the current view (also done\n"
             "        when a mouse rotation, pan or zoom ends: they follow the camera)\n");
  print_info("    h = list the layers and keys (and pcl_viewer's help)\n");
  print_info("  where options are:\n");
  print_info("    -layers L,...    = layers on at the start: points, normals, supports, curvature, mesh, surface, quads\n"
             "                       (default: ");
  print_value("points");
  print_info(")\n    -screenshot F.png = draw once and write the window into F.png, then exit (no interaction)\n");
  print_info("    -camera C        = pcl_viewer's camera (its -cam): a .cam file, or\n"
             "                       clip_near,far/focal x,y,z/position x,y,z/view_up x,y,z/fovy/win_w,h/win_x,y\n"
             "                       as the 'c' key prints it; replaces the camera options below\n");
  print_info("    -keys K,...      = with -screenshot: press these keys in order first (a scripted session)\n");
  print_info("    -mesh F.ply      = the mesh layer from a file (pss_mesh output) instead of PSSReconstruction\n");
  print_info("    -point_size N    = point size in pixels (default: ");
  print_value("%d", kDefaultPointSize);
  print_info(")\n    -normal_scale L  = length of the normals (default: the median support radius)\n");
  pss::tools::CameraSettings::printHelp();
  pss::tools::printSupportHelp(help);
  pss::tools::printNormalsHelp(help);
  pss::tools::printKernelHelp(help);
  pss::tools::printThreadsHelp(false);
  pss::tools::printHelpTail("also show PCL's own reader messages");
}

bool endsWith(const std::string& s, const std::string& ext) {
  if (s.size() < ext.size()) return false;
  std::string e = s.substr(s.size() - ext.size());
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e == ext;
}

Settings parseCommandLine(int argc, char** argv, bool& help) {
  Settings s;
  pss::tools::OptionParser parser(kTool);
  s.support.addTo(parser);
  s.cam.addTo(parser);
  parser.flag("-v", [&] { s.verbose = true; });
  parser.value("-layers", [&](const std::string& a, const std::string& v) {
    s.layers.fill(false);
    std::stringstream ss(v);
    std::string item;
    while (std::getline(ss, item, ',')) {
      int found = -1;
      for (int l = 0; l < kLayers; ++l)
        if (item == kLayerNames[l]) found = l;
      if (found < 0)
        throw UsageError("option " + a + ": unknown layer '" + item +
                         "' (points, normals, supports, curvature, mesh, surface, quads)");
      s.layers[found] = true;
    }
  });
  parser.value("-screenshot", [&](const std::string& a, const std::string& v) {
    if (!endsWith(v, ".png")) throw UsageError("option " + a + ": '" + v + "' must be a .png file");
    s.screenshot = v;
  });
  parser.value("-keys", [&](const std::string& a, const std::string& v) {
    std::stringstream ss(v);
    std::string item;
    while (std::getline(ss, item, ',')) {
      bool known = item == "h" || item == "y";
      for (int l = 0; l < kLayers; ++l) known = known || item == kLayerKeys[l];
      if (!known) throw UsageError("option " + a + ": '" + item + "' is not a layer key (k n b v m t y h)");
      s.keys.push_back(item);
    }
  });
  parser.value("-camera", [&](const std::string&, const std::string& v) { s.camera = v; });
  parser.value("-mesh", [&](const std::string& a, const std::string& v) {
    if (!endsWith(v, ".ply")) throw UsageError("option " + a + ": '" + v + "' must be a .ply file");
    s.mesh = v;
  });
  parser.value("-point_size", [&](const std::string& a, const std::string& v) {
    s.point_size = pss::tools::parseIntAtLeast(a, v, 1);
  });
  parser.value("-normal_scale", [&](const std::string& a, const std::string& v) {
    s.normal_scale = pss::tools::parsePositive(a, v);
  });
  s.inputs = parser.parse(argc, argv, help);
  if (help) return s;
  if (s.inputs.empty()) throw UsageError("no input file");
  for (const std::string& f : s.inputs) {
    try {
      pss::io::formatFromPath(f);
    } catch (const pcl::PCLException&) {
      throw UsageError("'" + f + "': unknown extension (expected .pcd or .ply)");
    }
  }
  s.support.check();
  s.input = s.inputs[0];
  return s;
}

// ---------------------------------------------------------------------------------------
// Colour

/** A rainbow from blue (low) through green to red (high), fully saturated; \a u in [0, 1]. */
void rainbow(double u, double rgb[3]) {
  u = std::clamp(u, 0.0, 1.0);
  const double h = (1.0 - u) * 4.0;  // 4 blue, 2 green, 0 red
  const int k = std::min(3, static_cast<int>(h));
  const double f = h - k;
  const double table[5][3] = {{1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 1, 1}, {0, 0, 1}};
  for (int c = 0; c < 3; ++c) rgb[c] = (1 - f) * table[k][c] + f * table[k + 1][c];
}

/** The 2nd and 98th percentile of the finite \a values (widened when they coincide). */
std::pair<double, double> robustRange(std::vector<double> values) {
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }), values.end());
  if (values.empty()) return {0.0, 1.0};
  std::sort(values.begin(), values.end());
  double lo = values[static_cast<std::size_t>(0.02 * (values.size() - 1))];
  double hi = values[static_cast<std::size_t>(0.98 * (values.size() - 1))];
  if (!(hi > lo)) lo -= 0.5 * std::abs(lo) + 0.5, hi += 0.5 * std::abs(hi) + 0.5;
  return {lo, hi};
}

// ---------------------------------------------------------------------------------------
// One input and its layers, in the world frame of its VIEWPOINT (world = R p + t).

struct Input {
  std::string path;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector4f origin = Eigen::Vector4f::Zero();
  Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
  std::vector<Eigen::Vector3d> grid;  // stored points of an organized cloud (the sensor camera)
  int grid_width = 0, grid_height = 0;
  pss::SurfaceSamples samples;        // stored frame
  std::vector<Eigen::Vector3d> normals;  // unit, per sample (the input's or estimated)
  bool normals_estimated = false;
  double typical_radius = 0;
  std::function<pcl::PointCloud<pcl::PointNormal>()> project;  // PSSProjection of the input
  std::function<pcl::PolygonMesh()> reconstruct;               // PSSReconstruction of the input
  std::shared_ptr<const pss::PointSetSurface> surface;
  std::unique_ptr<pss::RayIntersection> caster;
  std::unique_ptr<pss::AdaptiveDisplaySampler> sampler;  // the quads layer, its queue kept across views

  Eigen::Vector3d world(const Eigen::Vector3d& p) const { return R * p + t; }
};

template <typename PointT>
void loadTyped(const Settings& s, const pcl::PCLPointCloud2& blob, const pss::io::CloudFields& fields, Input& in) {
  auto cloud = std::make_shared<pcl::PointCloud<PointT>>();
  pss::io::fromCloud2(blob, *cloud, in.path);
  const pss::tools::SurfaceSettings& st = s.support;
  st.checkK<PointT>(pss::tools::countFinite(*cloud, in.path), in.path);
  if (cloud->height > 1) {
    in.grid.resize(cloud->size());
    for (std::size_t i = 0; i < cloud->size(); ++i) in.grid[i] = (*cloud)[i].getVector3fMap().template cast<double>();
  }
  in.grid_width = static_cast<int>(cloud->width);
  in.grid_height = static_cast<int>(cloud->height);
  in.samples = st.samples(*cloud, in.path);
  if (st.selectsScale<PointT>())
    pss::tools::SurfaceSettings::printChosenRadii(in.samples.radii.data(), in.samples.radii.size());
  if (in.samples.hasNormals() && fields.has_normals) {
    in.normals = in.samples.normals;
  } else {
    try {
      in.normals = pss::estimateNormals(in.samples.positions, 16, st.threads);
      pss::OrientNormalsOptions oo;
      oo.threads = st.threads;
      pss::orientNormals(in.samples.positions, in.normals, oo);
    } catch (const pcl::PCLException& e) {
      throw pss::InvalidInputError("'" + in.path + "': normals: " + pss::tools::messageOf(e));
    }
    in.normals_estimated = true;
  }
  for (Eigen::Vector3d& n : in.normals)
    if (n.norm() > 0) n.normalize();
  try {
    in.surface = std::make_shared<const pss::PointSetSurface>(in.samples, st.surface);
  } catch (const pcl::PCLException& e) {
    throw pss::InvalidInputError("'" + in.path + "': " + pss::tools::messageOf(e));
  }
  in.typical_radius = in.surface->typicalRadius();
  const std::string path = in.path;
  in.project = [cloud, &st, path] {
    pss::PSSProjection<PointT> proj;
    proj.setInputCloud(cloud);
    st.configure<PointT>(proj);
    pss::PSSProjectionOptions o;
    o.surface = st.surface;
    o.support = st.setup<PointT>().options;
    o.threads = st.threads;
    proj.setOptions(o);
    pcl::PointCloud<pcl::PointNormal> out;
    try {
      proj.process(out);
    } catch (const pcl::PCLException& e) {
      throw pss::InvalidInputError("'" + path + "': projection: " + pss::tools::messageOf(e));
    }
    for (std::size_t i = 0; i < out.size(); ++i)
      if (proj.getStatus()[i] != pss::PointStatus::Ok) out[i].curvature = std::numeric_limits<float>::quiet_NaN();
    return out;
  };
  in.reconstruct = [cloud, &st, path] {
    pss::PSSReconstruction<PointT> rec;
    rec.setInputCloud(cloud);
    st.configure<PointT>(rec);
    pss::PSSReconstructionOptions o;
    o.surface = st.surface;
    if (o.surface.normal_method == pss::NormalMethod::Covariance) o.surface.normal_method = pss::PSSReconstructionOptions().surface.normal_method;
    o.support = st.setup<PointT>().options;
    o.threads = st.threads;
    rec.setOptions(o);
    pcl::PolygonMesh mesh;
    try {
      rec.reconstruct(mesh);
    } catch (const pcl::PCLException& e) {
      throw pss::InvalidInputError("'" + path + "': mesh: " + pss::tools::messageOf(e));
    }
    return mesh;
  };
}

std::unique_ptr<Input> loadOne(const Settings& s, const std::string& path) {
  auto in = std::make_unique<Input>();
  in->path = path;
  pcl::PCLPointCloud2 blob;
  const pss::io::CloudFields fields = pss::tools::loadInput(path, s.verbose, blob, "input", &in->origin, &in->orientation);
  s.support.checkNormals(fields, path);
  in->R = in->orientation.normalized().toRotationMatrix().cast<double>();
  in->t = in->origin.head<3>().cast<double>();
  pss::tools::dispatchPointType(fields, [&](auto point, const char* name) {
    loadTyped<decltype(point)>(s, blob, fields, *in);
    print_info("Surface of ");
    print_value("%zu", in->samples.size());
    print_info(" samples as ");
    print_value("%s", name);
    print_info(" (typical radius ");
    print_value("%g", in->typical_radius);
    print_info(", normals %s)\n", in->normals_estimated ? "estimated" : "from the input");
    return 0;
  });
  return in;
}

// ---------------------------------------------------------------------------------------
// The viewer

class Viewer {
public:
  Viewer(const Settings& s, std::vector<std::unique_ptr<Input>>& inputs) : s_(s), inputs_(inputs) {
    const bool offscreen = !s.screenshot.empty();
    viewer_ = std::make_unique<pcl::visualization::PCLVisualizer>(kTool, !offscreen);
    vtkRenderWindow* window = viewer_->getRenderWindow();
    if (offscreen) window->SetOffScreenRendering(1);
    viewer_->setShowFPS(false);
    viewer_->setBackgroundColor(kBackground[0], kBackground[1], kBackground[2]);
    viewer_->setSize(s.cam.width, s.cam.height);
    // The ray-cast image lives in a renderer behind the visualizer's (layer 0, not interactive).
    main_ = viewer_->getRendererCollection()->GetFirstRenderer();
    background_ = vtkSmartPointer<vtkRenderer>::New();
    background_->SetLayer(0);
    background_->InteractiveOff();
    background_->SetBackground(kBackground[0], kBackground[1], kBackground[2]);
    window->SetNumberOfLayers(2);
    main_->SetLayer(1);
    window->AddRenderer(background_);
    image_actor_ = vtkSmartPointer<vtkActor2D>::New();
    image_mapper_ = vtkSmartPointer<vtkImageMapper>::New();
    image_mapper_->SetColorWindow(255.0);
    image_mapper_->SetColorLevel(127.5);
    image_actor_->SetMapper(image_mapper_);
    image_actor_->SetPosition(0, 0);
    image_actor_->VisibilityOff();
    background_->AddActor2D(image_actor_);
    setInitialCamera();
    if (!offscreen) {
      viewer_->registerKeyboardCallback([this](const pcl::visualization::KeyboardEvent& e) { onKey(e); });
      auto follow = vtkSmartPointer<vtkCallbackCommand>::New();
      follow->SetCallback(&Viewer::onInteractionEnd);
      follow->SetClientData(this);
      viewer_->getInteractorStyle()->AddObserver(vtkCommand::EndInteractionEvent, follow);
    }
    for (int l = 0; l < kLayers; ++l)
      if (s.layers[l]) setLayer(static_cast<Layer>(l), true);
    for (const std::string& key : s.keys) {
      if (!offscreen) break;
      main_->ResetCameraClippingRange();
      onKey(pcl::visualization::KeyboardEvent(true, key, static_cast<unsigned char>(key[0]), false, false, false), true);
    }
  }

  /** Draws once and writes the window into \a path. */
  void screenshot(const std::string& path) {
    vtkRenderWindow* window = viewer_->getRenderWindow();
    main_->ResetCameraClippingRange();
    window->Render();
    const int* size = window->GetSize();
    const int w = size[0], h = size[1];
    unsigned char* pixels = window->GetPixelData(0, 0, w - 1, h - 1, 0);
    if (!pixels) throw pss::IOError("cannot read the rendered window back");
    pss::io::RgbImage image(w, h);
    for (int y = 0; y < h; ++y)  // VTK's rows go bottom up
      std::copy(pixels + static_cast<std::size_t>(h - 1 - y) * w * 3, pixels + static_cast<std::size_t>(h - y) * w * 3,
                image.pixel(0, y));
    delete[] pixels;
    pcl::console::TicToc tt;
    tt.tic();
    pss::io::saveRgbPng(path, image);
    pss::tools::printSaved(path, tt.toc(), std::to_string(w) + " x " + std::to_string(h) + " RGB");
  }

  void spin() {
    printKeys();
    viewer_->spin();
  }

private:
  void setInitialCamera() {
    const Input& in = *inputs_[0];
    std::vector<Eigen::Vector3d> positions;
    for (const auto& i : inputs_)  // the orbit frames all inputs (in the first one's stored frame)
      for (const Eigen::Vector3d& p : i->samples.positions)
        positions.push_back(in.R.transpose() * (i->world(p) - in.t));
    std::string described;
    pss::PinholeCamera c =
        s_.cam.camera(in.grid, in.grid_width, in.grid_height, positions, in.origin, in.orientation, described);
    const Eigen::Vector3d eye = in.world(c.eye), forward = in.R * c.forward, up = in.R * c.up;
    double centre_distance = 1.0;
    if (!positions.empty()) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const Eigen::Vector3d& p : positions) mean += p;
      mean /= static_cast<double>(positions.size());
      centre_distance = std::max(1e-6, (in.world(mean) - eye).dot(forward));
    }
    const Eigen::Vector3d focal = eye + centre_distance * forward;
    viewer_->setCameraPosition(eye.x(), eye.y(), eye.z(), focal.x(), focal.y(), focal.z(), up.x(), up.y(), up.z());
    const double tan_half = c.fx > 0 ? 0.5 * c.height / c.fy : c.tan_half_fov;
    viewer_->setCameraFieldOfView(2.0 * std::atan(tan_half));
    viewer_->setSize(c.width, c.height);
    main_->ResetCameraClippingRange();
    if (!s_.camera.empty()) {
      std::string program = kTool, option = "-cam", value = s_.camera;
      char* argv[] = {&program[0], &option[0], &value[0], nullptr};
      bool ok = false;
      {
        pss::tools::QuietPcl quiet(s_.verbose);
        ok = viewer_->getCameraParameters(3, argv);
      }
      if (!ok) throw pss::InvalidInputError("-camera: cannot read camera parameters from '" + s_.camera + "'");
      described = "-camera " + s_.camera;
      const int* size = viewer_->getRenderWindow()->GetSize();
      c.width = size[0], c.height = size[1];
    }
    print_info("Camera: ");
    print_value("%s", described.c_str());
    print_info(", window ");
    print_value("%d x %d\n", c.width, c.height);
  }

  static std::string id(Layer l, std::size_t k) { return std::string(kLayerNames[l]) + "_" + std::to_string(k); }

  /** A colour per input: warm white for the first, then distinct hues. */
  static void inputColour(std::size_t k, double rgb[3]) {
    static const double c[4][3] = {{0.92, 0.90, 0.85}, {0.55, 0.80, 1.00}, {1.00, 0.70, 0.45}, {0.70, 1.00, 0.60}};
    std::copy(c[k % 4], c[k % 4] + 3, rgb);
  }

  void setLayer(Layer l, bool on) {
    shown_[l] = on;
    if (l == Surface) {
      if (on) traceSurface();
      image_actor_->SetVisibility(on ? 1 : 0);
      return;
    }
    for (std::size_t k = 0; k < inputs_.size(); ++k) {
      const std::string name = id(l, k);
      if (!on) {
        viewer_->removePointCloud(name);
        viewer_->removeShape(name);
        continue;
      }
      add(l, k, name);
    }
  }

  void add(Layer l, std::size_t k, const std::string& name) {
    const Input& in = *inputs_[k];
    double rgb[3];
    inputColour(k, rgb);
    if (l == Points) {
      auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
      for (const Eigen::Vector3d& p : in.samples.positions) {
        const Eigen::Vector3d w = in.world(p);
        cloud->push_back(pcl::PointXYZ(float(w.x()), float(w.y()), float(w.z())));
      }
      pcl::visualization::PointCloudColorHandlerCustom<pcl::PointXYZ> colour(cloud, 255 * rgb[0], 255 * rgb[1], 255 * rgb[2]);
      viewer_->addPointCloud<pcl::PointXYZ>(cloud, colour, name);
      viewer_->setPointCloudRenderingProperties(pcl::visualization::PCL_VISUALIZER_POINT_SIZE, s_.point_size, name);
    } else if (l == Normals) {
      auto cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
      for (std::size_t i = 0; i < in.samples.size(); ++i) {
        const Eigen::Vector3d w = in.world(in.samples.positions[i]), n = in.R * in.normals[i];
        pcl::PointNormal p;
        p.getVector3fMap() = w.cast<float>();
        p.getNormalVector3fMap() = n.cast<float>();
        cloud->push_back(p);
      }
      const double scale = s_.normal_scale > 0 ? s_.normal_scale : in.typical_radius;
      const int level = std::max(1, static_cast<int>(cloud->size() / kMaxGlyphs));
      viewer_->addPointCloudNormals<pcl::PointNormal>(cloud, level, scale, name);
      viewer_->setPointCloudRenderingProperties(pcl::visualization::PCL_VISUALIZER_COLOR, 1.0, 0.85, 0.2, name);
    } else if (l == Supports) {
      viewer_->addModelFromPolyData(supportGlyphs(in), name);
      viewer_->setShapeRenderingProperties(pcl::visualization::PCL_VISUALIZER_COLOR, 0.90, 0.55, 0.30, name);
      viewer_->setShapeRenderingProperties(pcl::visualization::PCL_VISUALIZER_OPACITY, 1.0, name);
    } else if (l == Curvature) {
      if (!curvature_.count(k)) curvature_[k] = curvatureCloud(in);
      pcl::visualization::PointCloudColorHandlerRGBField<pcl::PointXYZRGB> colour(curvature_[k]);
      viewer_->addPointCloud<pcl::PointXYZRGB>(curvature_[k], colour, name);
      viewer_->setPointCloudRenderingProperties(pcl::visualization::PCL_VISUALIZER_POINT_SIZE, s_.point_size + 1, name);
    } else if (l == Mesh) {
      pcl::PolygonMesh mesh;
      if (!meshes_.count(k)) {
        if (!s_.mesh.empty() && k == 0) {
          pss::tools::QuietPcl quiet(s_.verbose);
          if (pcl::io::loadPLYFile(s_.mesh, mesh) < 0 || mesh.polygons.empty())
            throw pss::IOError("cannot read a mesh from '" + s_.mesh + "'");
        } else {
          print_info("Meshing %s ...\n", in.path.c_str());
          mesh = in.reconstruct();
        }
        // Vertices to the world frame of the input.
        pcl::PointCloud<pcl::PointXYZ> v;
        pcl::fromPCLPointCloud2(mesh.cloud, v);
        for (pcl::PointXYZ& p : v) p.getVector3fMap() = in.world(p.getVector3fMap().cast<double>()).cast<float>();
        pcl::toPCLPointCloud2(v, mesh.cloud);
        print_info("Mesh: ");
        print_value("%zu", mesh.polygons.size());
        print_info(" faces, ");
        print_value("%zu", v.size());
        print_info(" vertices\n");
        meshes_[k] = mesh;
      }
      viewer_->addPolygonMesh(meshes_[k], name);
      viewer_->setPointCloudRenderingProperties(pcl::visualization::PCL_VISUALIZER_COLOR, kBaseColour[0], kBaseColour[1],
                                                kBaseColour[2], name);
    } else if (l == Quads) {
      viewer_->addModelFromPolyData(sampleQuads(k), name);
      viewer_->setShapeRenderingProperties(pcl::visualization::PCL_VISUALIZER_COLOR, kBaseColour[0], kBaseColour[1],
                                           kBaseColour[2], name);
      auto actors = viewer_->getShapeActorMap();
      const auto it = actors->find(name);
      if (it != actors->end())
        if (vtkActor* actor = vtkActor::SafeDownCast(it->second)) {
          vtkProperty* p = actor->GetProperty();
          p->BackfaceCullingOn();
          p->LightingOn();
          p->SetInterpolationToGouraud();  // the corner normals, interpolated
          p->SetAmbient(0.15), p->SetDiffuse(0.85), p->SetSpecular(0.0);
        }
    }
  }

  /** The current view of the window as a pinhole camera in the world frame. */
  pss::PinholeCamera currentCamera() const {
    vtkCamera* vc = main_->GetActiveCamera();
    const int* size = viewer_->getRenderWindow()->GetSize();
    const int w = std::max(2, size[0]), h = std::max(2, size[1]);
    double pos[3], focal[3], up[3];
    vc->GetPosition(pos);
    vc->GetFocalPoint(focal);
    vc->GetViewUp(up);
    return pss::PinholeCamera::lookAt(Eigen::Vector3d(pos), Eigen::Vector3d(focal), Eigen::Vector3d(up), w, h,
                                      vc->GetViewAngle());
  }

  /** \a world in the stored frame of \a in. */
  static pss::PinholeCamera storedCamera(const Input& in, const pss::PinholeCamera& world) {
    pss::PinholeCamera c = world;
    c.eye = in.R.transpose() * (world.eye - in.t);
    c.forward = in.R.transpose() * world.forward;
    c.right = in.R.transpose() * world.right;
    c.up = in.R.transpose() * world.up;
    return c;
  }

  void ensureCaster(Input& in) const {
    if (in.caster) return;
    pss::RayIntersectionOptions ro;
    ro.threads = s_.support.threads;
    try {
      in.caster.reset(new pss::RayIntersection(in.surface, ro));
    } catch (const pcl::PCLException& e) {
      throw pss::InvalidInputError("'" + in.path + "': " + pss::tools::messageOf(e));
    }
  }

  /** The valid quads of adaptive sampling of input \a k from the current camera, as polygons
   *  with their corner normals (world frame), wound counter-clockwise on screen (VTK's front). */
  vtkSmartPointer<vtkPolyData> sampleQuads(std::size_t k) {
    Input& in = *inputs_[k];
    ensureCaster(in);
    if (!in.sampler) {
      pss::DisplayOptions o;
      o.threads = s_.support.threads;
      in.sampler.reset(new pss::AdaptiveDisplaySampler(*in.caster, o));
    }
    pcl::console::TicToc tt;
    tt.tic();
    const pss::PinholeCamera c = storedCamera(in, currentCamera());
    const pss::DisplayFrame frame = in.sampler->render(c);
    auto points = vtkSmartPointer<vtkPoints>::New();
    auto polys = vtkSmartPointer<vtkCellArray>::New();
    auto normals = vtkSmartPointer<vtkFloatArray>::New();
    normals->SetNumberOfComponents(3);
    normals->SetName("Normals");
    for (const pss::DisplayQuad& q : frame.quads) {
      vtkIdType ids[4];
      for (int j = 0; j < 4; ++j) {
        const int corner = (4 - j) % 4;  // 0, 3, 2, 1: image y runs down, so the footprint order is clockwise on screen
        const Eigen::Vector3d p = in.world(q.corner[corner]), n = in.R * q.normal[corner];
        ids[j] = points->InsertNextPoint(p.x(), p.y(), p.z());
        normals->InsertNextTuple3(n.x(), n.y(), n.z());
      }
      polys->InsertNextCell(4, ids);
    }
    auto data = vtkSmartPointer<vtkPolyData>::New();
    data->SetPoints(points);
    data->SetPolys(polys);
    data->GetPointData()->SetNormals(normals);
    print_info("Adaptive sampling of ");
    print_value("%s", in.path.c_str());
    print_info(": ");
    print_value("%zu", frame.quads.size());
    print_info(" quads (");
    print_value("%zu", frame.reused_quads);
    print_info(" reused), ");
    print_value("%zu", frame.rays.size());
    print_info(" rays for ");
    print_value("%d x %d", c.width, c.height);
    print_info(" pixels, in ");
    print_value("%g", tt.toc());
    print_info(" ms\n");
    return data;
  }

  /** The projected points of \a in coloured by their mean curvature, in the world frame. */
  static pcl::PointCloud<pcl::PointXYZRGB>::Ptr curvatureCloud(const Input& in) {
    print_info("Projecting %s ...\n", in.path.c_str());
    const pcl::PointCloud<pcl::PointNormal> projected = in.project();
    std::vector<double> values;
    for (const pcl::PointNormal& p : projected) values.push_back(p.curvature);
    const auto range = robustRange(values);
    auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZRGB>>();
    std::size_t coloured = 0;
    for (const pcl::PointNormal& p : projected) {
      if (!std::isfinite(p.curvature) || !p.getVector3fMap().allFinite()) continue;
      double c[3];
      rainbow((p.curvature - range.first) / (range.second - range.first), c);
      const Eigen::Vector3d w = in.world(p.getVector3fMap().cast<double>());
      pcl::PointXYZRGB q(static_cast<std::uint8_t>(std::lround(255 * c[0])), static_cast<std::uint8_t>(std::lround(255 * c[1])),
                         static_cast<std::uint8_t>(std::lround(255 * c[2])));
      q.getVector3fMap() = w.cast<float>();
      cloud->push_back(q);
      ++coloured;
    }
    print_info("Mean curvature of ");
    print_value("%zu", coloured);
    print_info(" projected points: colour range [");
    print_value("%g, %g", range.first, range.second);
    print_info("] (2nd to 98th percentile, blue to red)\n");
    return cloud;
  }

  /** Discs of the radii (normal to the sample's normal) or the ellipsoids, as polygons. */
  static vtkSmartPointer<vtkPolyData> supportGlyphs(const Input& in) {
    auto points = vtkSmartPointer<vtkPoints>::New();
    auto polys = vtkSmartPointer<vtkCellArray>::New();
    const std::size_t n = in.samples.size();
    const std::size_t step = std::max<std::size_t>(1, n / kMaxGlyphs);
    const bool ellipsoids = in.samples.mode == pss::SupportMode::Ellipsoid;
    constexpr int kSides = 16, kRings = 6;
    for (std::size_t i = 0; i < n; i += step) {
      const Eigen::Vector3d& p = in.samples.positions[i];
      if (ellipsoids) {
        const Eigen::Matrix3d H = in.samples.inverse_transforms[i].inverse();  // unit sphere -> ellipsoid
        const vtkIdType base = points->GetNumberOfPoints();
        for (int r = 0; r <= kRings; ++r) {
          const double theta = M_PI * r / kRings;
          for (int a = 0; a < kSides; ++a) {
            const double phi = 2 * M_PI * a / kSides;
            const Eigen::Vector3d u(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
            const Eigen::Vector3d w = in.world(p + H * u);
            points->InsertNextPoint(w.x(), w.y(), w.z());
          }
        }
        for (int r = 0; r < kRings; ++r)
          for (int a = 0; a < kSides; ++a) {
            const vtkIdType q[4] = {base + r * kSides + a, base + r * kSides + (a + 1) % kSides,
                                    base + (r + 1) * kSides + (a + 1) % kSides, base + (r + 1) * kSides + a};
            polys->InsertNextCell(4, q);
          }
      } else {
        const double h = in.samples.mode == pss::SupportMode::PerPoint ? in.samples.radii[i] : in.samples.radius;
        Eigen::Vector3d nrm = in.normals[i];
        if (!(nrm.norm() > 0)) nrm = Eigen::Vector3d::UnitZ();
        const Eigen::Vector3d e1 = nrm.unitOrthogonal(), e2 = nrm.cross(e1);
        vtkIdType q[kSides];
        for (int a = 0; a < kSides; ++a) {
          const double phi = 2 * M_PI * a / kSides;
          const Eigen::Vector3d w = in.world(p + h * (std::cos(phi) * e1 + std::sin(phi) * e2));
          q[a] = points->InsertNextPoint(w.x(), w.y(), w.z());
        }
        polys->InsertNextCell(kSides, q);
      }
    }
    auto data = vtkSmartPointer<vtkPolyData>::New();
    data->SetPoints(points);
    data->SetPolys(polys);
    return data;
  }

  /** Ray-casts every input's surface from the current camera into the background image. */
  void traceSurface() {
    const pss::PinholeCamera world = currentCamera();
    const int w = world.width, h = world.height;
    pcl::console::TicToc tt;
    tt.tic();
    const std::size_t pixels = static_cast<std::size_t>(w) * h;
    std::vector<double> depth(pixels, std::numeric_limits<double>::infinity()), light(pixels, 0.0);
    for (const auto& in : inputs_) {
      ensureCaster(*in);
      const pss::PinholeCamera c = storedCamera(*in, world);
      pss::RayTracingOptions to;
      to.ambient = 0.15;
      const pss::RayTracer tracer(*in->caster, to);
      std::vector<pss::RayHit> hits;
      std::vector<pss::TracedShade> shades;
      tracer.trace(c.rays(), hits, shades);
      for (std::size_t k = 0; k < pixels; ++k)
        if (hits[k].hit() && hits[k].t < depth[k]) depth[k] = hits[k].t, light[k] = shades[k].light;
    }
    auto image = vtkSmartPointer<vtkImageData>::New();
    image->SetDimensions(w, h, 1);
    image->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
    std::size_t hit_count = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const std::size_t k = static_cast<std::size_t>(y) * w + x;
        auto* rgb = static_cast<unsigned char*>(image->GetScalarPointer(x, h - 1 - y, 0));  // VTK rows bottom up
        const bool hit = std::isfinite(depth[k]);
        hit_count += hit;
        const double v = std::clamp(light[k], 0.0, 1.0);
        for (int c = 0; c < 3; ++c)
          rgb[c] = static_cast<unsigned char>(std::lround(255.0 * (hit ? kBaseColour[c] * v : kBackground[c])));
      }
    image_mapper_->SetInputData(image);
    image_mapper_->Modified();
    print_info("Ray-cast ");
    print_value("%d x %d", w, h);
    print_info(" pixels in ");
    print_value("%g", tt.toc());
    print_info(" ms: ");
    print_value("%zu", hit_count);
    print_info(" hits\n");
  }

  /** Recomputes the view-dependent layers (the ray-cast surface, the quads) that are shown for
   *  the current camera; the quads reuse the queue of the earlier views. */
  void recomputeViewLayers() {
    if (shown_[Quads]) {
      setLayer(Quads, false);
      setLayer(Quads, true);
    }
    if (shown_[Surface]) traceSurface();
  }

  /** The end of a mouse interaction (rotate, pan, zoom): the view layers follow the camera. */
  static void onInteractionEnd(vtkObject*, unsigned long, void* self, void*) {
    Viewer& v = *static_cast<Viewer*>(self);
    if (!v.shown_[Surface] && !v.shown_[Quads]) return;
    try {
      v.recomputeViewLayers();
      v.viewer_->getRenderWindow()->Render();
    } catch (const std::exception& e) {
      pcl::console::print_error("[%s] %s\n", kTool, e.what());
    }
  }

  void printKeys() const {
    print_info("[%s] layers (key = layer : state):\n", kTool);
    for (int l = 0; l < kLayers; ++l)
      print_info("    %s = %-9s : %-3s  %s\n", kLayerKeys[l], kLayerNames[l], shown_[l] ? "on" : "off", kLayerText[l]);
    print_info("    y = recompute the ray-cast surface and the quads for the current view (also done when a\n"
               "        mouse rotation, pan or zoom ends)\n");
  }

  /** A key press; \a rethrow (scripted keys) passes failures on instead of printing them. */
  void onKey(const pcl::visualization::KeyboardEvent& e, bool rethrow = false) {
    if (!e.keyDown()) return;
    const std::string key = e.getKeySym();
    try {
      if (key == "h") {
        printKeys();
        return;
      }
      if (key == "y") {
        if (!shown_[Surface] && !shown_[Quads]) setLayer(Surface, true);
        else recomputeViewLayers();
        viewer_->getRenderWindow()->Render();
        return;
      }
      for (int l = 0; l < kLayers; ++l)
        if (key == kLayerKeys[l]) {
          setLayer(static_cast<Layer>(l), !shown_[l]);
          print_info("[%s] %s %s\n", kTool, kLayerNames[l], shown_[l] ? "on" : "off");
          viewer_->getRenderWindow()->Render();
        }
    } catch (const pcl::PCLException& ex) {
      if (rethrow) throw;
      print_error("[%s] error: %s\n", kTool, pss::tools::messageOf(ex).c_str());
    }
  }

  const Settings& s_;
  std::vector<std::unique_ptr<Input>>& inputs_;
  std::unique_ptr<pcl::visualization::PCLVisualizer> viewer_;
  vtkRenderer* main_ = nullptr;
  vtkSmartPointer<vtkRenderer> background_;
  vtkSmartPointer<vtkActor2D> image_actor_;
  vtkSmartPointer<vtkImageMapper> image_mapper_;
  std::array<bool, kLayers> shown_{};
  std::map<std::size_t, pcl::PolygonMesh> meshes_;
  std::map<std::size_t, pcl::PointCloud<pcl::PointXYZRGB>::Ptr> curvature_;
};

int runTool(const Settings& s) {
  if (!s.screenshot.empty()) pss::tools::checkOutputPath(s.screenshot);
  if (!s.mesh.empty() && !std::filesystem::is_regular_file(s.mesh))
    throw pss::IOError("cannot read the mesh '" + s.mesh + "': no such file");
  std::vector<std::unique_ptr<Input>> inputs;
  for (const std::string& path : s.inputs) inputs.push_back(loadOne(s, path));
  const char* display = std::getenv("DISPLAY");
  if (!display || !*display)
    throw std::runtime_error(
        "no display: DISPLAY is not set, and the visualizer needs an X server even for -screenshot "
        "(run under xvfb-run -a)");
#ifdef PSS_VIEWER_HAVE_X11
  // VTK aborts the process when it cannot open the display: check first, and keep this
  // connection open while VTK's opens (an X server resets when its last client leaves, and a
  // connection during the reset fails).
  std::unique_ptr<Display, int (*)(Display*)> x(XOpenDisplay(nullptr), XCloseDisplay);
  if (!x)
    throw std::runtime_error(std::string("no display: cannot open the X display '") + display +
                             "' (run under xvfb-run -a)");
#endif
  Viewer viewer(s, inputs);
  if (!s.screenshot.empty())
    viewer.screenshot(s.screenshot);
  else
    viewer.spin();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return pss::tools::toolMain(kTool, argc, argv, parseCommandLine, runTool, printHelp);
}
