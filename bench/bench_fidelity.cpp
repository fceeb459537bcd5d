// Suite "fidelity" (issue 11): how close to the true surface each method gets on noisy scans of
// real meshes, PSS with its library defaults against its peers at their best settings.
//
// Models: man and mannequin-devil (shared data cgal/*.off, CC0), 60 000 points area-uniform
// (20 000 with -quick), isotropic Gaussian noise sigma = 0.2 x mean spacing (sqrt(area / n)),
// fixed seeds. Each model twice: with the true face normals (case <model>_normals) and with
// positions only (case <model>). Methods, all on the same noisy cloud:
//   pss      pss::PSSProjection (denoise) and pss::PSSReconstruction (mesh) with the library
//            defaults, no radius or k (runPss; setKSearch(16) only when the defaults throw)
//   mls      pcl::MovingLeastSquares, order 2, best radius of {2,3,4,6,8} x spacing (no mesh)
//   apss     MeshLab's APSS (meshlabserver under xvfb-run): projection at the best filter scale
//            of {2,3,4,6}, Marching Cubes (APSS) at resolution 200 with that scale; without
//            normals MeshLab's own "Compute normals for point sets" (K 16) runs first
//   poisson  pcl::Poisson depth 8 (mesh only); without normals it gets the normals of the PSS
//            projection (covariance normals, unsigned) oriented by pss::orientNormals
// Measures (exact point-to-triangle distances, bench/mesh_distance.h): denoise_mean = mean
// distance of the projected points to the true mesh; mesh_acc = of 200 000 area-uniform samples
// of the method's mesh to the true mesh; mesh_com = of 200 000 samples of the true mesh to the
// method's mesh (INFO: 99th percentiles and maxima, where holes and spurious sheets show).
// milk (data/milk.pcd, a Kinect scan, no truth): RMS of the points of each of the carton's three
// visible flat sides (RANSAC planes of the input) about their own least-squares plane, for the
// input, pss and mls at 4 x spacing (the radius a user would pick).
// seconds: pss projection + mesh; mls its best run; apss its best projection run + the marching
// cubes run (wall seconds of each meshlabserver process, start-up and PLY i/o included; MeshLab
// runs APSS on one thread); poisson the reconstruction. Every measurement is one run (-repeats
// is not used); 2 threads wherever a method has them.
#include "bench_common.h"
#include "bench_meshdata.h"
#include "mesh_distance.h"

#include <pss/surface/orient_normals.h>
#include <pss/surface/pss_projection.h>
#include <pss/surface/pss_reconstruction.h>

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/io/pcd_io.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <pcl/surface/mls.h>
#include <pcl/surface/poisson.h>

#include <Eigen/Eigenvalues>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace pss {
namespace bench {
namespace {

using CloudN = pcl::PointCloud<pcl::PointNormal>;
using CloudXYZ = pcl::PointCloud<pcl::PointXYZ>;
using V3 = Eigen::Vector3d;
using Points = std::vector<V3>;
using Faces = std::vector<Eigen::Vector3i>;

constexpr int kThreads = 2;
const double kNan = std::numeric_limits<double>::quiet_NaN();

Points positions(const CloudN& c) {
  Points p(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) p[i] = c[i].getVector3fMap().cast<double>();
  return p;
}

// ---------------------------------------------------------------- PSS, with the library defaults

struct PssRun {
  CloudN projected;  ///< one point per input point, in input order; NaN where it failed
  pcl::PolygonMesh mesh;
  double denoise_s = kNan, mesh_s = kNan;
  std::string support = "default";  ///< "default", or "k16" after the fallback
  double cell = kNan;
  bool normals_estimated = false;
};

/** The PSS calls of the suite: projection of the cloud's own points and (when \a mesh) the mesh,
 *  both with the library defaults (no setSearchRadius / setKSearch). When the defaults throw
 *  (no support given), the message goes to an INFO line and setKSearch(16), today's tool
 *  default, is used instead. Swap the defaults here. */
template <typename PointT>
PssRun runPss(const typename pcl::PointCloud<PointT>::Ptr& cloud, bool mesh, const std::string& tag) {
  PssRun r;
  {
    pss::PSSProjection<PointT> proj;
    proj.setInputCloud(cloud);
    pss::PSSProjectionOptions o;
    o.threads = kThreads;
    proj.setOptions(o);
    double t0 = now();
    try {
      proj.process(r.projected);
    } catch (const std::exception& e) {
      std::printf("INFO fidelity %s pss projection with the library defaults threw (%s); fallback setKSearch(16), the "
                  "tool default\n", tag.c_str(), e.what());
      proj.setKSearch(16);
      r.support = "k16";
      t0 = now();
      proj.process(r.projected);
    }
    r.denoise_s = now() - t0;
  }
  if (mesh) {
    pss::PSSReconstruction<PointT> rec;
    rec.setInputCloud(cloud);
    pss::PSSReconstructionOptions o;
    o.threads = kThreads;
    rec.setOptions(o);
    double t0 = now();
    try {
      rec.reconstruct(r.mesh);
    } catch (const std::exception& e) {
      std::printf("INFO fidelity %s pss reconstruction with the library defaults threw (%s); fallback setKSearch(16), "
                  "the tool default\n", tag.c_str(), e.what());
      rec.setKSearch(16);
      r.support += r.support == "k16" ? "" : "+mesh_k16";
      t0 = now();
      rec.reconstruct(r.mesh);
    }
    r.mesh_s = now() - t0;
    r.cell = rec.getCellSize();
    r.normals_estimated = rec.getNormalsEstimated();
  }
  return r;
}

// ---------------------------------------------------------------- PCL's MLS and Poisson

struct MlsRun {
  CloudN out;
  pcl::PointIndices corr;  ///< input index of every output point (the output is not in input order on 2 threads)
  double seconds = kNan;
};

MlsRun runMls(const CloudXYZ::Ptr& cloud, double radius) {
  MlsRun r;
  const double t0 = now();
  pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal> mls;
  mls.setInputCloud(cloud);
  mls.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  mls.setSearchRadius(radius);
  mls.setPolynomialOrder(2);
  mls.setComputeNormals(true);
  mls.setNumberOfThreads(kThreads);
  mls.process(r.out);
  r.seconds = now() - t0;
  if (mls.getCorrespondingIndices()) r.corr = *mls.getCorrespondingIndices();
  return r;
}

double runPoisson(const CloudN::Ptr& cloud, pcl::PolygonMesh& mesh) {
  const double t0 = now();
  pcl::Poisson<pcl::PointNormal> poisson;
  poisson.setInputCloud(cloud);
  poisson.setSearchMethod(pcl::search::KdTree<pcl::PointNormal>::Ptr(new pcl::search::KdTree<pcl::PointNormal>));
  poisson.setDepth(8);
  poisson.setThreads(kThreads);
  poisson.reconstruct(mesh);
  return now() - t0;
}

// ---------------------------------------------------------------- MeshLab (meshlabserver)

bool onPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  if (!path) return false;
  std::stringstream ss(path);
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    if (dir.empty()) continue;
    if (access((dir + "/" + name).c_str(), X_OK) == 0) return true;
  }
  return false;
}

/** Binary little-endian PLY of points (x y z, and nx ny nz when \a normals is not null). */
bool writePly(const std::string& path, const Points& p, const Points* normals) {
  std::ofstream out(path, std::ios::binary);
  out << "ply\nformat binary_little_endian 1.0\nelement vertex " << p.size()
      << "\nproperty float x\nproperty float y\nproperty float z\n";
  if (normals) out << "property float nx\nproperty float ny\nproperty float nz\n";
  out << "end_header\n";
  for (std::size_t i = 0; i < p.size(); ++i) {
    float v[6] = {float(p[i].x()), float(p[i].y()), float(p[i].z()), 0, 0, 0};
    if (normals) v[3] = float((*normals)[i].x()), v[4] = float((*normals)[i].y()), v[5] = float((*normals)[i].z());
    out.write(reinterpret_cast<const char*>(v), sizeof(float) * (normals ? 6 : 3));
  }
  return bool(out);
}

/** Vertices (x y z, and nx ny nz when present) and triangles (polygons fanned) of an ascii or
 *  binary little-endian PLY, as meshlabserver writes them. */
bool readPly(const std::string& path, Points& v, Points& n, Faces& f) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) return false;
  struct Prop {
    std::string name, type, count_type;
    bool list = false;
  };
  struct Element {
    std::string name;
    std::size_t count = 0;
    std::vector<Prop> props;
  };
  std::vector<Element> elements;
  bool binary = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "format") {
      std::string fmtname;
      ls >> fmtname;
      if (fmtname == "binary_little_endian") binary = true;
      else if (fmtname != "ascii") return false;
    } else if (key == "element") {
      Element e;
      ls >> e.name >> e.count;
      elements.push_back(e);
    } else if (key == "property" && !elements.empty()) {
      Prop p;
      ls >> p.type;
      if (p.type == "list") {
        p.list = true;
        ls >> p.count_type >> p.type;
      }
      ls >> p.name;
      elements.back().props.push_back(p);
    } else if (key == "end_header") {
      break;
    }
  }
  auto size = [](const std::string& t) -> int {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
    if (t == "double" || t == "float64") return 8;
    return 0;
  };
  auto readValue = [&](const std::string& t) -> double {
    if (!binary) {
      double x = 0;
      in >> x;
      return x;
    }
    unsigned char b[8] = {0};
    const int s = size(t);
    in.read(reinterpret_cast<char*>(b), s);
    if (t == "char" || t == "int8") return double(*reinterpret_cast<std::int8_t*>(b));
    if (t == "uchar" || t == "uint8") return double(b[0]);
    if (t == "short" || t == "int16") return double(*reinterpret_cast<std::int16_t*>(b));
    if (t == "ushort" || t == "uint16") return double(*reinterpret_cast<std::uint16_t*>(b));
    if (t == "int" || t == "int32") return double(*reinterpret_cast<std::int32_t*>(b));
    if (t == "uint" || t == "uint32") return double(*reinterpret_cast<std::uint32_t*>(b));
    if (t == "float" || t == "float32") return double(*reinterpret_cast<float*>(b));
    return *reinterpret_cast<double*>(b);
  };
  for (const auto& e : elements)
    for (const auto& p : e.props)
      if (size(p.type) == 0 || (p.list && size(p.count_type) == 0)) return false;
  v.clear(), n.clear(), f.clear();
  for (const Element& e : elements) {
    const bool vertex = e.name == "vertex", face = e.name == "face";
    bool has_normals = false;
    for (const auto& p : e.props) has_normals |= vertex && p.name == "nx";
    for (std::size_t i = 0; i < e.count; ++i) {
      V3 x = V3::Zero(), nx = V3::Zero();
      for (const Prop& p : e.props) {
        if (p.list) {
          const int k = int(readValue(p.count_type));
          std::vector<int> idx(std::max(k, 0));
          for (int& j : idx) j = int(readValue(p.type));
          if (face && (p.name == "vertex_indices" || p.name == "vertex_index"))
            for (int t = 1; t + 1 < k; ++t) f.emplace_back(idx[0], idx[t], idx[t + 1]);
          continue;
        }
        const double val = readValue(p.type);
        if (!vertex) continue;
        if (p.name == "x") x[0] = val;
        if (p.name == "y") x[1] = val;
        if (p.name == "z") x[2] = val;
        if (p.name == "nx") nx[0] = val;
        if (p.name == "ny") nx[1] = val;
        if (p.name == "nz") nx[2] = val;
      }
      if (vertex) {
        v.push_back(x);
        if (has_normals) n.push_back(nx);
      }
    }
  }
  return !in.fail();
}

// Internal parameter names of MeshLab 2020.09 (filter_mls, filter_meshing); meshlabserver
// aborts on a script whose parameter set differs from the filter's.
std::string apssScript(bool estimate_normals, bool mesh, double scale, int resolution) {
  std::ostringstream s;
  s << "<!DOCTYPE FilterScript>\n<FilterScript>\n";
  if (estimate_normals)
    s << " <filter name=\"Compute normals for point sets\">\n"
         "  <Param type=\"RichInt\" value=\"16\" name=\"K\"/>\n"
         "  <Param type=\"RichInt\" value=\"0\" name=\"smoothIter\"/>\n"
         "  <Param type=\"RichBool\" value=\"false\" name=\"flipFlag\"/>\n"
         "  <Param type=\"RichPoint3f\" x=\"0\" y=\"0\" z=\"0\" name=\"viewPos\"/>\n"
         " </filter>\n";
  s << " <filter name=\"" << (mesh ? "Marching Cubes (APSS)" : "MLS projection (APSS)") << "\">\n";
  if (!mesh)
    s << "  <Param type=\"RichMesh\" value=\"0\" name=\"ControlMesh\"/>\n"
         "  <Param type=\"RichMesh\" value=\"0\" name=\"ProxyMesh\"/>\n"
         "  <Param type=\"RichBool\" value=\"false\" name=\"SelectionOnly\"/>\n";
  s << "  <Param type=\"RichFloat\" value=\"" << scale << "\" name=\"FilterScale\"/>\n"
       "  <Param type=\"RichFloat\" value=\"0.0001\" name=\"ProjectionAccuracy\"/>\n"
       "  <Param type=\"RichInt\" value=\"15\" name=\"MaxProjectionIters\"/>\n"
       "  <Param type=\"RichFloat\" value=\"1\" name=\"SphericalParameter\"/>\n"
       "  <Param type=\"RichBool\" value=\"true\" name=\"AccurateNormal\"/>\n";
  if (!mesh)
    s << "  <Param type=\"RichInt\" value=\"0\" name=\"MaxSubdivisions\"/>\n"
         "  <Param type=\"RichFloat\" value=\"30\" name=\"ThAngleInDegree\"/>\n";
  else
    s << "  <Param type=\"RichInt\" value=\"" << resolution << "\" name=\"Resolution\"/>\n";
  s << " </filter>\n</FilterScript>\n";
  return s.str();
}

/** A temporary directory under /tmp, removed with the object. */
struct TempDir {
  std::string path;
  TempDir() {
    char tmpl[] = "/tmp/pss_fidelity_XXXXXX";
    if (mkdtemp(tmpl)) path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
};

struct MeshlabRun {
  bool ok = false;
  double seconds = kNan;  ///< wall seconds of the xvfb-run + meshlabserver subprocess
  Points v, n;
  Faces f;
  std::string error;
};

/** xvfb-run -a meshlabserver -i in -o out -m vn [-s script] in \a dir. */
MeshlabRun meshlab(const std::string& dir, const std::string& in, const std::string& script_text, const std::string& tag) {
  MeshlabRun r;
  const std::string script = dir + "/" + tag + ".mlx", out = dir + "/" + tag + "_out.ply", log = dir + "/" + tag + ".log";
  std::string cmd = "xvfb-run -a meshlabserver -i '" + in + "' -o '" + out + "' -m vn";
  if (!script_text.empty()) {
    std::ofstream(script) << script_text;
    cmd += " -s '" + script + "'";
  }
  cmd += " > '" + log + "' 2>&1";
  const double t0 = now();
  const int rc = std::system(cmd.c_str());
  r.seconds = now() - t0;
  if (rc != 0 || !readPly(out, r.v, r.n, r.f)) {
    std::ifstream lf(log);
    std::string line, last;
    while (std::getline(lf, line))
      if (!line.empty()) last = line;
    if (last.size() > 200) last = last.substr(last.size() - 200);
    r.error = "exit " + std::to_string(rc) + ": " + last;
    return r;
  }
  std::error_code ec;
  std::filesystem::remove(out, ec);
  r.ok = true;
  return r;
}

// ---------------------------------------------------------------- measures

struct MeshMeasure {
  DistanceStats acc, com;
  std::size_t vertices = 0, faces = 0;
  bool ok = false;
};

MeshMeasure measureMesh(const Points& v, const Faces& f, const MeshDistance& truth, const Points& truth_samples,
                        std::size_t samples) {
  MeshMeasure m;
  m.vertices = v.size();
  m.faces = f.size();
  if (f.empty() || !(meshArea(v, f) > 0.0)) {
    m.acc.mean = m.acc.p99 = m.acc.max = m.com.mean = m.com.p99 = m.com.max = kNan;
    return m;
  }
  m.acc = distanceStats(truth.distances(positions(*sampleMesh(v, f, samples, 4242)), kThreads));
  const MeshDistance mine(v, f);
  m.com = distanceStats(mine.distances(truth_samples, kThreads));
  m.ok = true;
  return m;
}

/** Distances of \a pts to the truth; \a expected points (the input count) of which the missing ones
 *  count as failed. */
DistanceStats measureDenoise(const Points& pts, std::size_t expected, const MeshDistance& truth) {
  std::vector<double> d = truth.distances(pts, kThreads);
  if (d.size() < expected) d.resize(expected, kNan);
  return distanceStats(d);
}

Points finitePoints(const CloudN& c) {
  Points p;
  p.reserve(c.size());
  for (const auto& q : c)
    if (std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z)) p.push_back(q.getVector3fMap().cast<double>());
  return p;
}

/** Fraction of the normals agreeing in sign with the reference (diagnostic only). */
double signAgreement(const Points& n, const Points& ref) {
  std::size_t agree = 0, total = 0;
  for (std::size_t i = 0; i < std::min(n.size(), ref.size()); ++i) {
    if (!n[i].allFinite() || !(n[i].squaredNorm() > 0.0)) continue;
    ++total;
    agree += n[i].dot(ref[i]) > 0.0;
  }
  return total ? double(agree) / double(total) : kNan;
}

struct Result {
  double denoise = kNan, acc = kNan, com = kNan, seconds = kNan;
};

void printResult(const std::string& c, const std::string& method, const Result& r) {
  std::printf("BENCH fidelity case=%s method=%s denoise_mean=%s mesh_acc=%s mesh_com=%s seconds=%s\n", c.c_str(),
              method.c_str(), fmt(r.denoise).c_str(), fmt(r.acc).c_str(), fmt(r.com).c_str(), fmt(r.seconds, 3).c_str());
  std::fflush(stdout);
}

void printMeshInfo(const std::string& c, const std::string& method, const MeshMeasure& m) {
  std::printf("INFO fidelity case=%s method=%s mesh_vertices=%zu mesh_faces=%zu acc_p99=%s acc_max=%s com_p99=%s "
              "com_max=%s\n", c.c_str(), method.c_str(), m.vertices, m.faces, fmt(m.acc.p99).c_str(), fmt(m.acc.max).c_str(),
              fmt(m.com.p99).c_str(), fmt(m.com.max).c_str());
}

void printDenoiseInfo(const std::string& c, const std::string& method, const DistanceStats& d, const std::string& extra) {
  std::printf("INFO fidelity case=%s method=%s denoise_failed=%s denoise_p99=%s denoise_max=%s%s\n", c.c_str(),
              method.c_str(), fmt(d.failed, 3).c_str(), fmt(d.p99).c_str(), fmt(d.max).c_str(), extra.c_str());
}

// ---------------------------------------------------------------- the models

struct ModelData {
  std::string name;
  Points v;
  Faces f;
  std::unique_ptr<MeshDistance> truth;
  CloudN::Ptr noisy;       ///< noisy positions, true face normals
  CloudXYZ::Ptr noisy_xyz;  ///< the same positions only
  Points truth_samples;    ///< of the true mesh, for mesh_com
  double spacing = 0, sigma = 0, diagonal = 0;
  std::size_t mesh_samples = 200000;
  // MLS does not use normals: its sweep is run once per model and shared by both cases.
  bool mls_done = false;
  Result mls;
  double mls_scale = kNan;
  CloudN mls_best;
  DistanceStats mls_stats;
};

double ratio(double a, double b) { return (std::isfinite(a) && std::isfinite(b) && b > 0.0) ? a / b : kNan; }

void runMlsSweep(ModelData& m) {
  if (m.mls_done) return;
  m.mls_done = true;
  double best = std::numeric_limits<double>::infinity();
  for (double s : {2.0, 3.0, 4.0, 6.0, 8.0}) {
    try {
      MlsRun r = runMls(m.noisy_xyz, s * m.spacing);
      const DistanceStats d = measureDenoise(finitePoints(r.out), m.noisy->size(), *m.truth);
      std::printf("INFO fidelity model=%s method=mls sweep scale=%g radius=%s denoise_mean=%s failed=%s seconds=%s\n",
                  m.name.c_str(), s, fmt(s * m.spacing).c_str(), fmt(d.mean).c_str(), fmt(d.failed, 3).c_str(),
                  fmt(r.seconds, 3).c_str());
      std::fflush(stdout);
      if (std::isfinite(d.mean) && d.mean < best) {
        best = d.mean;
        m.mls_scale = s;
        m.mls.denoise = d.mean;
        m.mls.seconds = r.seconds;
        m.mls_stats = d;
        m.mls_best = std::move(r.out);
      }
    } catch (const std::exception& e) {
      std::printf("INFO fidelity model=%s method=mls sweep scale=%g failed (%s)\n", m.name.c_str(), s, e.what());
    }
  }
}

void runModelCase(ModelData& m, bool with_normals, bool have_meshlab, const std::string& no_meshlab) {
  const std::string c = m.name + (with_normals ? "_normals" : "");
  const std::string tag = "case=" + c;
  const std::size_t n = m.noisy->size();
  const Points noisy = positions(*m.noisy);
  Points true_normals(n);
  for (std::size_t i = 0; i < n; ++i) true_normals[i] = (*m.noisy)[i].getNormalVector3fMap().cast<double>();
  std::printf("INFO fidelity case=%s points=%zu normals=%s mean_spacing=%s noise_sigma=%s bbox_diagonal=%s "
              "truth_triangles=%zu mesh_samples=%zu\n", c.c_str(), n, with_normals ? "true_face_normals" : "none",
              fmt(m.spacing).c_str(), fmt(m.sigma).c_str(), fmt(m.diagonal).c_str(), m.f.size(), m.mesh_samples);
  {
    const DistanceStats in = measureDenoise(noisy, n, *m.truth);
    std::printf("INFO fidelity case=%s method=input denoise_mean=%s denoise_p99=%s (the noisy points themselves)\n",
                c.c_str(), fmt(in.mean).c_str(), fmt(in.p99).c_str());
  }

  // pss
  Result pss_r;
  CloudN pss_projected;
  try {
    PssRun r = with_normals ? runPss<pcl::PointNormal>(m.noisy, true, tag) : runPss<pcl::PointXYZ>(m.noisy_xyz, true, tag);
    const DistanceStats d = measureDenoise(finitePoints(r.projected), n, *m.truth);
    Points mv;
    Faces mf;
    fromPolygonMesh(r.mesh, mv, mf);
    const MeshMeasure mm = measureMesh(mv, mf, *m.truth, m.truth_samples, m.mesh_samples);
    pss_r = {d.mean, mm.acc.mean, mm.com.mean, r.denoise_s + r.mesh_s};
    printResult(c, "pss", pss_r);
    Points pn;
    for (const auto& p : r.projected) pn.push_back(p.getNormalVector3fMap().cast<double>());
    char extra[256];
    std::snprintf(extra, sizeof(extra), " support=%s denoise_s=%s mesh_s=%s cell=%s normals_estimated=%d "
                  "normal_sign_vs_truth=%s", r.support.c_str(), fmt(r.denoise_s, 3).c_str(), fmt(r.mesh_s, 3).c_str(),
                  fmt(r.cell).c_str(), int(r.normals_estimated), fmt(signAgreement(pn, true_normals), 4).c_str());
    printDenoiseInfo(c, "pss", d, extra);
    printMeshInfo(c, "pss", mm);
    pss_projected = std::move(r.projected);
  } catch (const std::exception& e) {
    std::printf("BENCH fidelity case=%s method=pss failed (%s)\n", c.c_str(), e.what());
  }

  // mls (shared by both cases of the model)
  runMlsSweep(m);
  if (std::isfinite(m.mls.denoise)) {
    printResult(c, "mls", m.mls);
    printDenoiseInfo(c, "mls", m.mls_stats,
                     " best_scale=" + fmt(m.mls_scale) + " radius=" + fmt(m.mls_scale * m.spacing) +
                         " (positions only: the same runs for both cases of the model)");
  } else {
    std::printf("BENCH fidelity case=%s method=mls failed (no radius of the sweep gave points)\n", c.c_str());
  }

  // apss
  Result apss_r;
  MeshMeasure apss_mesh;
  if (!have_meshlab) {
    std::printf("BENCH fidelity case=%s method=apss skipped (%s)\n", c.c_str(), no_meshlab.c_str());
  } else {
    TempDir dir;
    const std::string in = dir.path + "/in.ply";
    if (dir.path.empty() || !writePly(in, noisy, with_normals ? &true_normals : nullptr)) {
      std::printf("BENCH fidelity case=%s method=apss failed (cannot write the input PLY under /tmp)\n", c.c_str());
    } else {
      std::printf("INFO fidelity case=%s method=apss normals=%s seconds=wall of each xvfb-run meshlabserver process "
                  "(start-up and PLY i/o included; MeshLab's APSS runs on one thread)\n", c.c_str(),
                  with_normals ? "true_face_normals" :
                  "MeshLab's own 'Compute normals for point sets' (K=16, no smoothing, no viewpoint) in each script");
      const MeshlabRun idle = meshlab(dir.path, in, "", "idle");
      std::printf("INFO fidelity case=%s method=apss overhead_s=%s (meshlabserver reading and writing the cloud, no "
                  "filter)\n", c.c_str(), fmt(idle.seconds, 3).c_str());
      double best = std::numeric_limits<double>::infinity(), best_scale = kNan, best_s = kNan;
      DistanceStats best_d;
      for (double s : {2.0, 3.0, 4.0, 6.0}) {
        char t[32];
        std::snprintf(t, sizeof(t), "proj%g", s);
        const MeshlabRun r = meshlab(dir.path, in, apssScript(!with_normals, false, s, 0), t);
        if (!r.ok) {
          std::printf("INFO fidelity case=%s method=apss sweep scale=%g failed (%s)\n", c.c_str(), s, r.error.c_str());
          continue;
        }
        const DistanceStats d = measureDenoise(r.v, n, *m.truth);
        const double agree = signAgreement(r.n, true_normals);
        std::printf("INFO fidelity case=%s method=apss sweep scale=%g denoise_mean=%s failed=%s points=%zu "
                    "same_order=%d normal_sign_vs_truth=%s seconds=%s\n", c.c_str(), s, fmt(d.mean).c_str(),
                    fmt(d.failed, 3).c_str(), r.v.size(), int(r.v.size() == n), fmt(agree, 4).c_str(),
                    fmt(r.seconds, 3).c_str());
        std::fflush(stdout);
        if (std::isfinite(d.mean) && d.mean < best) best = d.mean, best_scale = s, best_s = r.seconds, best_d = d;
      }
      if (std::isfinite(best)) {
        const MeshlabRun mc = meshlab(dir.path, in, apssScript(!with_normals, true, best_scale, 200), "mc");
        apss_r.denoise = best;
        if (mc.ok) {
          apss_mesh = measureMesh(mc.v, mc.f, *m.truth, m.truth_samples, m.mesh_samples);
          apss_r.acc = apss_mesh.acc.mean;
          apss_r.com = apss_mesh.com.mean;
        } else {
          std::printf("INFO fidelity case=%s method=apss marching cubes failed (%s)\n", c.c_str(), mc.error.c_str());
        }
        apss_r.seconds = best_s + mc.seconds;
        printResult(c, "apss", apss_r);
        printDenoiseInfo(c, "apss", best_d,
                         " best_scale=" + fmt(best_scale) + " denoise_s=" + fmt(best_s, 3) + " mesh_s=" + fmt(mc.seconds, 3) +
                             " mesh=marching_cubes_apss res=200 scale=" + fmt(best_scale));
        if (mc.ok) printMeshInfo(c, "apss", apss_mesh);
      } else {
        std::printf("BENCH fidelity case=%s method=apss failed (no run of the sweep succeeded)\n", c.c_str());
      }
    }
  }

  // poisson
  Result poisson_r;
  try {
    CloudN::Ptr in(new CloudN);
    if (with_normals) {
      *in = *m.noisy;
    } else {
      // The normals of the PSS projection (at the projected points) on the noisy positions. For a
      // cloud without normals they are the covariance normals, without a consistent sign, so they
      // are oriented with pss::orientNormals (the orientation PSSReconstruction applies).
      if (pss_projected.size() != n) throw std::runtime_error("no PSS projection to take normals from");
      for (std::size_t i = 0; i < n; ++i) {
        const auto& q = pss_projected[i];
        if (!std::isfinite(q.x) || !std::isfinite(q.normal_x)) continue;
        pcl::PointNormal p = (*m.noisy)[i];
        p.getNormalVector3fMap() = q.getNormalVector3fMap();
        in->push_back(p);
      }
      Points ip = positions(*in), inn(in->size());
      for (std::size_t i = 0; i < in->size(); ++i) inn[i] = (*in)[i].getNormalVector3fMap().cast<double>();
      const double before = pss::orientationConsistency(ip, inn, 10, kThreads);
      pss::OrientNormalsOptions oo;
      oo.threads = kThreads;
      const pss::OrientNormalsResult orr = pss::orientNormals(*in, oo);
      for (std::size_t i = 0; i < in->size(); ++i) inn[i] = (*in)[i].getNormalVector3fMap().cast<double>();
      std::printf("INFO fidelity case=%s method=poisson normals=pss_projection_normals points=%zu consistency_before=%s "
                  "oriented_by=pss::orientNormals flipped=%zu consistency_after=%s (normals at the PSS projections, "
                  "positions the noisy points)\n", c.c_str(), in->size(), fmt(before, 4).c_str(), orr.flipped,
                  fmt(pss::orientationConsistency(ip, inn, 10, kThreads), 4).c_str());
    }
    pcl::PolygonMesh mesh;
    const double s = runPoisson(in, mesh);
    Points mv;
    Faces mf;
    fromPolygonMesh(mesh, mv, mf);
    const MeshMeasure mm = measureMesh(mv, mf, *m.truth, m.truth_samples, m.mesh_samples);
    poisson_r = {kNan, mm.acc.mean, mm.com.mean, s};
    printResult(c, "poisson", poisson_r);
    printMeshInfo(c, "poisson", mm);
  } catch (const std::exception& e) {
    std::printf("BENCH fidelity case=%s method=poisson failed (%s)\n", c.c_str(), e.what());
  }

  const double best_acc = std::fmin(apss_r.acc, poisson_r.acc), best_com = std::fmin(apss_r.com, poisson_r.com);
  std::printf("INFO fidelity case=%s ratio pss/mls_denoise=%s pss/apss_denoise=%s pss/best_mesh_acc=%s "
              "pss/best_mesh_com=%s pss/poisson_mesh_acc=%s pss/poisson_mesh_com=%s pss/apss_mesh_acc=%s "
              "pss/apss_mesh_com=%s\n", c.c_str(), fmt(ratio(pss_r.denoise, m.mls.denoise), 3).c_str(),
              fmt(ratio(pss_r.denoise, apss_r.denoise), 3).c_str(), fmt(ratio(pss_r.acc, best_acc), 3).c_str(),
              fmt(ratio(pss_r.com, best_com), 3).c_str(), fmt(ratio(pss_r.acc, poisson_r.acc), 3).c_str(),
              fmt(ratio(pss_r.com, poisson_r.com), 3).c_str(), fmt(ratio(pss_r.acc, apss_r.acc), 3).c_str(),
              fmt(ratio(pss_r.com, apss_r.com), 3).c_str());
  std::fflush(stdout);
}

/** Loads the model, samples and noises it, and checks the distance code on it. */
bool prepareModel(ModelData& m, const std::string& path, std::size_t n, std::size_t mesh_samples, std::uint64_t seed) {
  if (!loadOff(path, m.v, m.f) || m.f.empty()) return false;
  m.truth.reset(new MeshDistance(m.v, m.f));
  const double area = meshArea(m.v, m.f);
  m.spacing = std::sqrt(area / double(n));
  m.sigma = 0.2 * m.spacing;
  V3 lo = m.v[0], hi = m.v[0];
  for (const auto& p : m.v) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  m.diagonal = (hi - lo).norm();
  m.mesh_samples = mesh_samples;
  const CloudN::Ptr clean = sampleMesh(m.v, m.f, n, seed);
  m.noisy.reset(new CloudN(*clean));
  std::mt19937_64 rng(seed + 1);
  std::normal_distribution<double> g(0.0, m.sigma);
  for (auto& p : *m.noisy) {
    const double dx = g(rng), dy = g(rng), dz = g(rng);
    p.x = float(p.x + dx), p.y = float(p.y + dy), p.z = float(p.z + dz);
  }
  m.noisy_xyz.reset(new CloudXYZ);
  for (const auto& p : *m.noisy) m.noisy_xyz->push_back(pcl::PointXYZ(p.x, p.y, p.z));
  m.truth_samples = positions(*sampleMesh(m.v, m.f, mesh_samples, seed + 2));

  // Self-check of the distance code: the mesh's own vertices and clean samples are on it; random
  // points around it agree with a brute-force search over all triangles.
  const DistanceStats dv = distanceStats(m.truth->distances(m.v, kThreads));
  const DistanceStats ds = distanceStats(m.truth->distances(positions(*clean), kThreads));
  std::mt19937_64 r2(seed + 3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double worst = 0.0;
  for (int i = 0; i < 200; ++i) {
    const V3 p = lo - 0.2 * (hi - lo) + 1.4 * V3(u(r2), u(r2), u(r2)).cwiseProduct(hi - lo);
    double brute = std::numeric_limits<double>::infinity();
    for (const auto& t : m.f) brute = std::min(brute, (closestPointOnTriangle(p, m.v[t[0]], m.v[t[1]], m.v[t[2]]) - p).norm());
    worst = std::max(worst, std::abs(brute - m.truth->distance(p)));
  }
  const Eigen::Vector3i g3 = m.truth->gridSize();
  std::printf("INFO fidelity model=%s selfcheck vertices_max=%s clean_samples_max=%s (float coordinates) "
              "random_vs_bruteforce_max_diff=%s grid=%dx%dx%d cell=%s area=%s\n", m.name.c_str(), fmt(dv.max).c_str(),
              fmt(ds.max).c_str(), fmt(worst).c_str(), g3[0], g3[1], g3[2], fmt(m.truth->cellSize()).c_str(),
              fmt(area).c_str());
  std::fflush(stdout);
  return true;
}

// ---------------------------------------------------------------- milk: flatness of the sides

/** RMS distance of the points to their least-squares plane (smallest PCA eigenvalue). */
double planeRms(const Points& p, V3* normal = nullptr, V3* extent = nullptr) {
  if (p.size() < 3) return kNan;
  V3 c = V3::Zero();
  for (const auto& x : p) c += x;
  c /= double(p.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& x : p) cov += (x - c) * (x - c).transpose();
  cov /= double(p.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  if (normal) *normal = es.eigenvectors().col(0);
  if (extent) *extent = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return std::sqrt(std::max(0.0, es.eigenvalues()[0]));
}

void runMilk() {
  const std::string c = "milk";
  const std::string path = std::string(PSS_SOURCE_DATA_DIR) + "/milk.pcd";
  CloudXYZ raw;
  if (pcl::io::loadPCDFile(path, raw) != 0) {
    std::printf("BENCH fidelity_planes case=milk skipped (cannot read %s)\n", path.c_str());
    return;
  }
  CloudXYZ::Ptr cloud(new CloudXYZ);
  for (const auto& p : raw)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) cloud->push_back(p);
  const std::size_t n = cloud->size();
  // Mean spacing sqrt(area per point), the area per point from the disc of the 16 nearest
  // neighbours: pi r16^2 / 16 (on the area-uniform samples of the models this is sqrt(area / n)).
  double spacing = 0.0;
  {
    pcl::search::KdTree<pcl::PointXYZ> tree;
    tree.setInputCloud(cloud);
    pcl::Indices idx;
    std::vector<float> d2;
    for (std::size_t i = 0; i < n; ++i) {
      tree.nearestKSearch((*cloud)[i], 17, idx, d2);
      spacing += std::sqrt(double(d2.back())) * std::sqrt(M_PI / 16.0);
    }
    spacing /= double(n);
  }
  Points in(n);
  for (std::size_t i = 0; i < n; ++i) in[i] = (*cloud)[i].getVector3fMap().cast<double>();
  V3 lo = in[0], hi = in[0];
  for (const auto& p : in) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  // The sides: RANSAC planes of the input (fixed seed: PCL's sample consensus seeds 12345, one
  // thread), the inliers of each removed before the next. The scan is segmented (no table):
  // the candidates are the two vertical walls (about 0.2 x 0.1 m, perpendicular) and one sloped
  // panel of the gable top (about 0.1 x 0.06 m, some 55 degrees from a wall). A candidate is kept
  // when it holds >= 5 % of the points, its normal is at least 30 degrees from every kept side's
  // (another side, not a second piece of one), and its extent (sqrt(12) x the larger in-plane
  // standard deviation) is at most 0.3 m (a table or floor in view would be larger than the
  // carton); the first three kept are the sides.
  const double threshold = 0.005;  // about 2.7 x the RMS of the sides in the scan (see the report)
  std::srand(12345);
  std::vector<pcl::Indices> sides;
  std::vector<V3> side_normals;
  std::vector<char> used(n, 0);
  for (int it = 0; it < 8 && sides.size() < 3; ++it) {
    pcl::IndicesPtr remaining(new pcl::Indices);
    for (std::size_t i = 0; i < n; ++i)
      if (!used[i]) remaining->push_back(int(i));
    if (remaining->size() < n / 20) break;
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setOptimizeCoefficients(true);
    seg.setModelType(pcl::SACMODEL_PLANE);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setDistanceThreshold(threshold);
    seg.setMaxIterations(2000);
    seg.setNumberOfThreads(-1);  // serial: deterministic
    seg.setInputCloud(cloud);
    seg.setIndices(remaining);
    pcl::PointIndices inliers;
    pcl::ModelCoefficients coeffs;
    seg.segment(inliers, coeffs);
    if (inliers.indices.size() < 3) break;
    for (int i : inliers.indices) used[i] = 1;
    Points pts;
    for (int i : inliers.indices) pts.push_back(in[i]);
    V3 nrm, ext;
    const double rms = planeRms(pts, &nrm, &ext);
    double max_dot = 0.0;
    for (const auto& s : side_normals) max_dot = std::max(max_dot, std::abs(s.dot(nrm)));
    const double length = std::sqrt(12.0) * ext[2];
    const bool keep = inliers.indices.size() >= n / 20 && max_dot < std::cos(30.0 * M_PI / 180.0) && length <= 0.3;
    std::printf("INFO fidelity case=milk plane_candidate=%d inliers=%zu normal=%s,%s,%s extent=%sx%s input_rms=%s "
                "max_abs_dot_kept=%s kept=%d\n", it, inliers.indices.size(), fmt(nrm.x(), 3).c_str(),
                fmt(nrm.y(), 3).c_str(), fmt(nrm.z(), 3).c_str(), fmt(length, 3).c_str(),
                fmt(std::sqrt(12.0) * ext[1], 3).c_str(),
                fmt(rms).c_str(), fmt(max_dot, 3).c_str(), int(keep));
    if (keep) {
      sides.push_back(inliers.indices);
      side_normals.push_back(nrm);
    }
  }
  std::printf("INFO fidelity case=milk points=%zu mean_spacing=%s bbox_diagonal=%s ransac_threshold=%s sides=%zu "
              "mls_radius=4xspacing=%s (no truth: the middle of the sweep)\n", n, fmt(spacing).c_str(),
              fmt((hi - lo).norm()).c_str(), fmt(threshold).c_str(), sides.size(), fmt(4.0 * spacing).c_str());

  auto printSides = [&](const std::string& method, const std::vector<Points>& per_side) {
    std::string list;
    for (std::size_t s = 0; s < per_side.size(); ++s) list += (s ? "," : "") + fmt(planeRms(per_side[s]));
    std::printf("BENCH fidelity_planes case=%s method=%s side_rms=%s\n", c.c_str(), method.c_str(), list.c_str());
    std::fflush(stdout);
  };
  // Output points by input index (NaN / missing ones left out).
  auto gather = [&](const std::vector<V3>& by_input) {
    std::vector<Points> per(sides.size());
    for (std::size_t s = 0; s < sides.size(); ++s)
      for (int i : sides[s])
        if (by_input[i].allFinite()) per[s].push_back(by_input[i]);
    return per;
  };
  printSides("input", gather(in));
  try {
    const PssRun r = runPss<pcl::PointXYZ>(cloud, false, "case=milk");
    std::vector<V3> by(n, V3::Constant(kNan));
    for (std::size_t i = 0; i < n && i < r.projected.size(); ++i) by[i] = r.projected[i].getVector3fMap().cast<double>();
    printSides("pss", gather(by));
    std::printf("INFO fidelity case=milk method=pss support=%s seconds=%s\n", r.support.c_str(), fmt(r.denoise_s, 3).c_str());
  } catch (const std::exception& e) {
    std::printf("BENCH fidelity_planes case=milk method=pss failed (%s)\n", e.what());
  }
  try {
    const MlsRun r = runMls(cloud, 4.0 * spacing);
    std::vector<V3> by(n, V3::Constant(kNan));
    for (std::size_t j = 0; j < r.out.size() && j < r.corr.indices.size(); ++j)
      by[r.corr.indices[j]] = r.out[j].getVector3fMap().cast<double>();
    printSides("mls", gather(by));
    std::printf("INFO fidelity case=milk method=mls radius=%s points=%zu seconds=%s\n", fmt(4.0 * spacing).c_str(),
                r.out.size(), fmt(r.seconds, 3).c_str());
  } catch (const std::exception& e) {
    std::printf("BENCH fidelity_planes case=milk method=mls failed (%s)\n", e.what());
  }
}

}  // namespace

int runFidelity(int argc, char** argv) {
  const SuiteOptions so = parseSuiteOptions(argc, argv);
  const std::size_t n = so.quick ? 20000 : 60000;
  const std::size_t mesh_samples = so.quick ? 50000 : 200000;
  const std::string shared = sharedDataDir();
  const bool have_meshlab = onPath("meshlabserver") && onPath("xvfb-run");
  const std::string no_meshlab = !onPath("meshlabserver") ? "meshlabserver not installed" : "xvfb-run not installed";
  auto wanted = [&](const std::string& c) { return so.only.empty() || so.only == c; };
  const double t_start = now();
  struct Model {
    const char* name;
    std::uint64_t seed;
  };
  for (const Model& md : {Model{"man", 1101}, Model{"mannequin-devil", 2202}}) {
    const std::string name = md.name;
    const bool want_n = wanted(name + "_normals"), want_p = wanted(name);
    if (!want_n && !want_p) continue;
    if (shared.empty()) {
      if (want_n) std::printf("BENCH fidelity case=%s_normals skipped (no ../shared/data)\n", name.c_str());
      if (want_p) std::printf("BENCH fidelity case=%s skipped (no ../shared/data)\n", name.c_str());
      continue;
    }
    ModelData m;
    m.name = name;
    if (!prepareModel(m, shared + "/cgal/" + name + ".off", n, mesh_samples, md.seed)) {
      if (want_n) std::printf("BENCH fidelity case=%s_normals skipped (cannot read cgal/%s.off)\n", name.c_str(), name.c_str());
      if (want_p) std::printf("BENCH fidelity case=%s skipped (cannot read cgal/%s.off)\n", name.c_str(), name.c_str());
      continue;
    }
    if (want_n) runModelCase(m, true, have_meshlab, no_meshlab);
    if (want_p) runModelCase(m, false, have_meshlab, no_meshlab);
  }
  if (wanted("milk")) runMilk();
  std::printf("INFO fidelity total_seconds=%s\n", fmt(now() - t_start, 4).c_str());
  return 0;
}

}  // namespace bench
}  // namespace pss
