// Suite "complex": point-sampled cell complexes (seed ch. 9) against the plain PSS and
// pcl::Poisson on meshes with sharp edges. Cases: the fandisk (data/fandisk.off, its own mesh is
// the reference) and a 16 x 16-per-face cube whose vertices carry noise rounded off to a 1e-3
// grid (the exact cube is the reference). For each:
//   complex  pss::complexFromMesh at 30 deg (build_s) and pss::meshCellComplex (mesh_s);
//   pss      pss::PSSReconstruction over all vertices with their mesh normals, library defaults;
//   poisson  pcl::Poisson depth 8 on the same oriented points.
// Errors: the distance of the output mesh's vertices to the reference mesh (mean, max); the
// normal error at the reference vertices within one mean edge length of a sharp edge (not on
// it): the angle between the reference vertex normal and the normal of the output triangle
// closest to the vertex, averaged (reference_edge_normal_deg: the same for the reference mesh
// itself, the floor of this measure). Then the projection cost per point, onto the complex and
// onto the plain surface, of the input vertices moved off by 0.2 mean edge lengths (one
// thread each, the libraries' default tolerances; the plain surface without curvature).
#include "bench_common.h"
#include "mesh_distance.h"

#include <pss/cellcomplex/cell_complex.h>
#include <pss/cellcomplex/complex_mesh.h>
#include <pss/cellcomplex/mesh_complex.h>
#include <pss/io/triangle_mesh_io.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/pss_reconstruction.h>

#include <pcl/conversions.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/poisson.h>

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace pss {
namespace bench {
namespace {

using CloudN = pcl::PointCloud<pcl::PointNormal>;
using Points = std::vector<Eigen::Vector3d>;
using Faces = std::vector<Eigen::Vector3i>;
const double kNan = std::numeric_limits<double>::quiet_NaN();
const double kPi = 3.14159265358979323846;

struct Case {
  std::string name;
  Eigen::Matrix3Xd input_v;  // the mesh the methods get
  Eigen::Matrix3Xi input_f;
  Eigen::Matrix3Xd ref_v;  // the reference (same connectivity)
};

/** The n x n-per-face triangulated cube [0, 1]^3 (shared vertices on the edges). */
void cubeMesh(int n, Eigen::Matrix3Xd& v, Eigen::Matrix3Xi& f) {
  std::map<std::array<int, 3>, int> index;
  std::vector<std::array<int, 3>> verts;
  std::vector<Eigen::Vector3i> tris;
  const auto vertex = [&](const std::array<int, 3>& p) {
    const auto it = index.find(p);
    if (it != index.end()) return it->second;
    verts.push_back(p);
    return index[p] = int(verts.size()) - 1;
  };
  for (int a = 0; a < 3; ++a)
    for (int s = 0; s < 2; ++s) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      const auto at = [&](int i, int j) {
        std::array<int, 3> p{};
        p[std::size_t(a)] = s * n;
        p[std::size_t(b)] = i;
        p[std::size_t(c)] = j;
        return vertex(p);
      };
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          const int p00 = at(i, j), p10 = at(i + 1, j), p11 = at(i + 1, j + 1), p01 = at(i, j + 1);
          if (s == 1) {
            tris.emplace_back(p00, p10, p11);
            tris.emplace_back(p00, p11, p01);
          } else {
            tris.emplace_back(p00, p11, p10);
            tris.emplace_back(p00, p01, p11);
          }
        }
    }
  v.resize(3, Eigen::Index(verts.size()));
  for (std::size_t i = 0; i < verts.size(); ++i)
    for (int k = 0; k < 3; ++k) v(k, Eigen::Index(i)) = double(verts[i][std::size_t(k)]) / n;
  f.resize(3, Eigen::Index(tris.size()));
  for (std::size_t t = 0; t < tris.size(); ++t) f.col(Eigen::Index(t)) = tris[t];
}

Points toPoints(const Eigen::Matrix3Xd& m) {
  Points p(std::size_t(m.cols()));
  for (Eigen::Index i = 0; i < m.cols(); ++i) p[std::size_t(i)] = m.col(i);
  return p;
}
Faces toFaces(const Eigen::Matrix3Xi& m) {
  Faces f(std::size_t(m.cols()));
  for (Eigen::Index i = 0; i < m.cols(); ++i) f[std::size_t(i)] = m.col(i);
  return f;
}

/** Area-weighted vertex normals. */
Points vertexNormals(const Eigen::Matrix3Xd& v, const Eigen::Matrix3Xi& f) {
  Points n(std::size_t(v.cols()), Eigen::Vector3d::Zero());
  for (Eigen::Index t = 0; t < f.cols(); ++t) {
    const Eigen::Vector3d a = v.col(f(0, t)), b = v.col(f(1, t)), c = v.col(f(2, t));
    const Eigen::Vector3d w = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) n[std::size_t(f(k, t))] += w;
  }
  for (auto& x : n)
    if (x.norm() > 0) x.normalize();
  return n;
}

double meanEdge(const Eigen::Matrix3Xd& v, const Eigen::Matrix3Xi& f) {
  double s = 0;
  for (Eigen::Index t = 0; t < f.cols(); ++t)
    for (int k = 0; k < 3; ++k) s += (v.col(f(k, t)) - v.col(f((k + 1) % 3, t))).norm();
  return s / (3.0 * double(f.cols()));
}

double segmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

struct Output {
  double seconds = kNan;
  double mean_err = kNan, max_err = kNan, edge_normal_deg = kNan;
  std::size_t vertices = 0, faces = 0;
};

/** The vertices and triangles (polygons fanned) of a PCL mesh. */
void meshArrays(const pcl::PolygonMesh& mesh, Points& v, Faces& f) {
  pcl::PointCloud<pcl::PointXYZ> xyz;
  pcl::fromPCLPointCloud2(mesh.cloud, xyz);
  for (const auto& p : xyz) v.push_back(p.getVector3fMap().cast<double>());
  for (const auto& poly : mesh.polygons)
    for (std::size_t t = 1; t + 1 < poly.vertices.size(); ++t)
      f.emplace_back(int(poly.vertices[0]), int(poly.vertices[t]), int(poly.vertices[t + 1]));
}

/** The errors of an output mesh against the reference (see the file comment). */
void score(const Points& v, const Faces& f, const MeshDistance& ref, const Points& edge_vertices,
           const Points& edge_normals, int threads, Output& out) {
  out.vertices = v.size();
  out.faces = f.size();
  if (f.empty()) return;
  const DistanceStats st = distanceStats(ref.distances(v, threads));
  out.mean_err = st.mean;
  out.max_err = st.max;
  const MeshDistance mine(v, f);
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < edge_vertices.size(); ++i) {
    int tri = -1;
    mine.distance(edge_vertices[i], &tri);
    if (tri < 0) continue;
    const Eigen::Vector3i& t = f[std::size_t(tri)];
    const Eigen::Vector3d nt = (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]);
    if (!(nt.norm() > 0)) continue;
    sum += std::acos(std::min(1.0, std::abs(nt.normalized().dot(edge_normals[i])))) * 180.0 / kPi;
    ++n;
  }
  out.edge_normal_deg = n ? sum / double(n) : kNan;
}

}  // namespace

int runComplex(int argc, char** argv) {
  const SuiteOptions so = parseSuiteOptions(argc, argv);
  const int threads = omp_get_max_threads();
  std::vector<Case> cases;
  {
    Case c;
    c.name = "fandisk";
    const std::string path = std::string(PSS_SOURCE_DATA_DIR) + "/fandisk.off";
    const pss::io::TriangleMesh m = pss::io::loadTriangleMesh(path);
    c.input_v = m.vertices;
    c.input_f = m.triangles;
    c.ref_v = m.vertices;
    cases.push_back(c);
  }
  {
    Case c;
    c.name = "noisy_cube";
    cubeMesh(so.quick ? 8 : 16, c.ref_v, c.input_f);
    // Noise of 0.05 edge lengths per coordinate, rounded off to the 1e-3 grid.
    std::mt19937 rng(14);
    const double edge = 1.0 / (so.quick ? 8 : 16);
    std::uniform_real_distribution<double> u(-0.05 * edge, 0.05 * edge);
    c.input_v = c.ref_v;
    for (Eigen::Index i = 0; i < c.input_v.cols(); ++i)
      for (int k = 0; k < 3; ++k) c.input_v(k, i) = std::round((c.input_v(k, i) + u(rng)) * 1000.0) / 1000.0;
    cases.push_back(c);
  }

  for (const Case& c : cases) {
    if (!so.only.empty() && c.name != so.only) continue;
    const double edge = meanEdge(c.ref_v, c.input_f);
    const MeshDistance ref(toPoints(c.ref_v), toFaces(c.input_f));
    // The sharp edges of the reference and the vertices near them (not on them).
    MeshComplexInfo ref_info;
    complexFromMesh(c.ref_v, c.input_f, MeshComplexOptions(), &ref_info);
    std::vector<char> on_edge(std::size_t(c.ref_v.cols()), 0);
    for (const auto& e : ref_info.sharp_edges) on_edge[std::size_t(e[0])] = on_edge[std::size_t(e[1])] = 1;
    const Points ref_normals = vertexNormals(c.ref_v, c.input_f);
    Points edge_vertices, edge_normals;
    for (Eigen::Index i = 0; i < c.ref_v.cols(); ++i) {
      if (on_edge[std::size_t(i)]) continue;
      double d = std::numeric_limits<double>::infinity();
      for (const auto& e : ref_info.sharp_edges) d = std::min(d, segmentDistance(c.ref_v.col(i), c.ref_v.col(e[0]), c.ref_v.col(e[1])));
      if (d <= edge) {
        edge_vertices.push_back(c.ref_v.col(i));
        edge_normals.push_back(ref_normals[std::size_t(i)]);
      }
    }

    // The floor of the normal error: the reference mesh against itself (face normals against
    // the area-weighted vertex normals).
    Output floor;
    score(toPoints(c.ref_v), toFaces(c.input_f), ref, edge_vertices, edge_normals, threads, floor);

    // The complex.
    Output cx;
    MeshComplexInfo info;
    double build_s = kNan, mesh_s = kNan;
    CellComplex cc;
    ComplexMesh cm;
    for (int r = 0; r < so.repeats; ++r) {
      double t0 = now();
      CellComplex k = complexFromMesh(c.input_v, c.input_f, MeshComplexOptions(), &info);
      k.build();
      const double b = now() - t0;
      t0 = now();
      ComplexMesh m = meshCellComplex(k);
      const double s = now() - t0;
      if (r == 0 || b < build_s) build_s = b;
      if (r == 0 || s < mesh_s) mesh_s = s;
      if (r == 0) cc = std::move(k), cm = std::move(m);
    }
    cx.seconds = build_s + mesh_s;
    score(toPoints(cm.vertices), toFaces(cm.triangles), ref, edge_vertices, edge_normals, threads, cx);

    // The oriented points of the plain PSS and of Poisson: the input vertices and their normals.
    CloudN::Ptr cloud(new CloudN);
    const Points in_normals = vertexNormals(c.input_v, c.input_f);
    for (Eigen::Index i = 0; i < c.input_v.cols(); ++i) {
      pcl::PointNormal p;
      p.getVector3fMap() = c.input_v.col(i).cast<float>();
      p.getNormalVector3fMap() = in_normals[std::size_t(i)].cast<float>();
      cloud->push_back(p);
    }
    Output ps, po;
    std::shared_ptr<const PointSetSurface> surface;
    std::string pss_support = "default";
    {
      pcl::PolygonMesh best;
      for (int r = 0; r < so.repeats; ++r) {
        pss::PSSReconstruction<pcl::PointNormal> rec;
        rec.setInputCloud(cloud);
        pss::PSSReconstructionOptions o;
        o.threads = threads;
        rec.setOptions(o);
        pcl::PolygonMesh m;
        double t0 = now();
        try {
          rec.reconstruct(m);
        } catch (const std::exception& e) {
          if (r == 0) std::printf("INFO complex %s pss with the library defaults threw (%s); setKSearch(16)\n", c.name.c_str(), e.what());
          rec.setKSearch(16);
          pss_support = "k16";
          t0 = now();
          rec.reconstruct(m);
        }
        const double s = now() - t0;
        if (r == 0 || s < ps.seconds) ps.seconds = s;
        if (r == 0) best = m, surface = rec.getSurface();
      }
      Points v;
      Faces f;
      meshArrays(best, v, f);
      score(v, f, ref, edge_vertices, edge_normals, threads, ps);
    }
    {
      pcl::PolygonMesh best;
      for (int r = 0; r < so.repeats; ++r) {
        pcl::Poisson<pcl::PointNormal> poisson;
        poisson.setInputCloud(cloud);
        poisson.setSearchMethod(pcl::search::KdTree<pcl::PointNormal>::Ptr(new pcl::search::KdTree<pcl::PointNormal>));
        poisson.setDepth(8);
        poisson.setThreads(threads);
        pcl::PolygonMesh m;
        const double t0 = now();
        poisson.reconstruct(m);
        const double s = now() - t0;
        if (r == 0 || s < po.seconds) po.seconds = s;
        if (r == 0) best = m;
      }
      Points v;
      Faces f;
      meshArrays(best, v, f);
      score(v, f, ref, edge_vertices, edge_normals, threads, po);
    }

    std::printf("BENCH complex case=%s cells=%d/%d/%d build_s=%s mesh_s=%s complex_mean_err=%s pss_mean_err=%s "
                "poisson_mean_err=%s complex_edge_normal_deg=%s pss_edge_normal_deg=%s poisson_edge_normal_deg=%s\n",
                c.name.c_str(), info.points, info.curves, info.patches, fmt(build_s).c_str(), fmt(mesh_s).c_str(),
                fmt(cx.mean_err).c_str(), fmt(ps.mean_err).c_str(), fmt(po.mean_err).c_str(),
                fmt(cx.edge_normal_deg).c_str(), fmt(ps.edge_normal_deg).c_str(), fmt(po.edge_normal_deg).c_str());
    std::printf("BENCH complex_detail case=%s vertices=%ld mean_edge=%s edge_vertices=%zu threads=%d complex_s=%s "
                "pss_s=%s poisson_s=%s complex_max_err=%s pss_max_err=%s poisson_max_err=%s complex_faces=%zu "
                "pss_faces=%zu poisson_faces=%zu pss_support=%s reference_edge_normal_deg=%s\n",
                c.name.c_str(), long(c.input_v.cols()), fmt(edge).c_str(), edge_vertices.size(), threads,
                fmt(cx.seconds).c_str(), fmt(ps.seconds).c_str(), fmt(po.seconds).c_str(), fmt(cx.max_err).c_str(),
                fmt(ps.max_err).c_str(), fmt(po.max_err).c_str(), cx.faces, ps.faces, po.faces, pss_support.c_str(),
                fmt(floor.edge_normal_deg).c_str());

    // Projection cost per point, one thread each, same query points.
    std::mt19937 rng(3);
    std::normal_distribution<double> g(0.0, 1.0);
    const Eigen::Index nq = std::min<Eigen::Index>(c.input_v.cols(), so.quick ? 500 : 3000);
    Points q;
    for (Eigen::Index i = 0; i < nq; ++i) {
      const Eigen::Index k = i * (c.input_v.cols() / nq);
      const Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
      q.push_back(Eigen::Vector3d(c.input_v.col(k)) + 0.2 * edge * dir);
    }
    double complex_s = kNan, pss_s = kNan;
    std::size_t complex_ok = 0, pss_ok = 0;
    ProjectionOptions po_opt;
    po_opt.compute_curvature = false;
    for (int r = 0; r < so.repeats; ++r) {
      std::size_t ok = 0;
      double t0 = now();
      for (const auto& x : q) ok += cc.project(x).status == PointStatus::Ok;
      const double a = now() - t0;
      complex_ok = ok;
      ok = 0;
      t0 = now();
      for (const auto& x : q) ok += surface->project(x, po_opt).ok();
      const double b = now() - t0;
      pss_ok = ok;
      if (r == 0 || a < complex_s) complex_s = a;
      if (r == 0 || b < pss_s) pss_s = b;
    }
    const double complex_us = 1e6 * complex_s / double(q.size()), pss_us = 1e6 * pss_s / double(q.size());
    std::printf("BENCH complex_projection case=%s points=%zu threads=1 complex_us=%s pss_us=%s complex_ok=%zu pss_ok=%zu "
                "ratio=%s\n",
                c.name.c_str(), q.size(), fmt(complex_us).c_str(), fmt(pss_us).c_str(), complex_ok, pss_ok,
                fmt(complex_us / pss_us, 3).c_str());
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace bench
}  // namespace pss
