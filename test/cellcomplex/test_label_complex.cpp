// Tests of complexFromLabels (label_complex.h): cells fitted where the labels of a segmented
// cloud meet, on a cube (exact and noisy), a cylinder and the fandisk labelled by the patches
// of its mesh complex; bad input.
#include <pss/cellcomplex/label_complex.h>
#include <pss/cellcomplex/label_complex_pcl.h>
#include <pss/cellcomplex/mesh_complex.h>
#include <pss/common/exceptions.h>
#include <pss/io/triangle_mesh_io.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace {

using pss::CellComplex;
using pss::CellProjection;
using pss::PointStatus;
using V3 = Eigen::Vector3d;
const double kPi = 3.14159265358979323846;

struct Cloud {
  Eigen::Matrix3Xd points;
  std::vector<int> labels;
  Eigen::Matrix3Xd normals;  // the true ones
};

Cloud fromLists(const std::vector<V3>& p, const std::vector<int>& l, const std::vector<V3>& n) {
  Cloud c;
  c.points.resize(3, Eigen::Index(p.size()));
  c.normals.resize(3, Eigen::Index(p.size()));
  for (std::size_t i = 0; i < p.size(); ++i) {
    c.points.col(Eigen::Index(i)) = p[i];
    c.normals.col(Eigen::Index(i)) = n[i];
  }
  c.labels = l;
  return c;
}

/** The unit cube's surface, an n x n grid per face at the cell centres (spacing 1 / n, no
 *  point on an edge), label = face id 0..5 (axis a = id / 2 at value id % 2); noise of
 *  standard deviation \a sigma along the face normal. */
Cloud cubeCloud(int n, double sigma = 0.0, unsigned seed = 1, int dense_face = -1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<V3> p, nn;
  std::vector<int> l;
  for (int a = 0; a < 3; ++a)
    for (int v = 0; v < 2; ++v) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      const int m = 2 * a + v == dense_face ? 2 * n : n;  // a face sampled twice as densely
      for (int i = 0; i < m; ++i)
        for (int j = 0; j < m; ++j) {
          V3 x, nrm = V3::Zero();
          x(a) = v;
          x(b) = (i + 0.5) / m;
          x(c) = (j + 0.5) / m;
          nrm(a) = v == 0 ? -1.0 : 1.0;
          if (sigma > 0.0) x += sigma * noise(rng) * nrm;
          p.push_back(x);
          nn.push_back(nrm);
          l.push_back(2 * a + v);
        }
    }
  return fromLists(p, l, nn);
}

V3 cubeCorner(int i) { return V3(i & 1, (i >> 1) & 1, (i >> 2) & 1); }

/** Distance from x to the nearest of the cube's 12 edges. */
double distanceToCubeEdges(const V3& x) {
  double best = 1e300;
  for (int a = 0; a < 3; ++a)
    for (int u = 0; u < 2; ++u)
      for (int v = 0; v < 2; ++v) {
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        V3 q;
        q(a) = std::clamp(x(a), 0.0, 1.0);
        q(b) = u;
        q(c) = v;
        best = std::min(best, (x - q).norm());
      }
  return best;
}

int countDim(const CellComplex& cc, int dim) {
  int n = 0;
  for (const pss::Cell& c : cc.cells()) n += c.dim == dim;
  return n;
}

TEST(LabelComplex, CubeHasEightTwelveSixWithExactCornersAndEdges) {
  const int n = 12;
  const Cloud cloud = cubeCloud(n);
  pss::LabelComplexInfo info;
  CellComplex cc = pss::complexFromLabels(cloud.points, cloud.labels, pss::LabelComplexOptions(), &info);
  std::printf("cube %d x %d per face: %d points, %d curves, %d patches; %d seeds, %d dropped; spacing %.4g\n", n, n,
              info.points, info.curves, info.patches, info.seeds, info.seeds_dropped, info.spacing[0]);
  EXPECT_EQ(info.points, 8);
  EXPECT_EQ(info.curves, 12);
  EXPECT_EQ(info.patches, 6);
  ASSERT_EQ(countDim(cc, 0), info.points);
  // Corners: the three face planes are fitted exactly, so their intersection is exact.
  std::vector<int> hit(8, 0);
  for (const pss::Cell& c : cc.cells()) {
    if (c.dim == 0) {
      int best = 0;
      for (int i = 1; i < 8; ++i)
        if ((c.samples[0].position - cubeCorner(i)).norm() < (c.samples[0].position - cubeCorner(best)).norm())
          best = i;
      EXPECT_LT((c.samples[0].position - cubeCorner(best)).norm(), 1e-9);
      ++hit[std::size_t(best)];
    }
    if (c.dim == 1) {
      EXPECT_EQ(c.boundary.size(), 2u);
      EXPECT_GE(c.samples.size(), std::size_t(n - 4));
      for (const pss::CellSample& s : c.samples) EXPECT_LT(distanceToCubeEdges(s.position), 1e-9);
    }
    if (c.dim == 2) {
      EXPECT_EQ(c.boundary.size(), 4u);
      EXPECT_EQ(c.samples.size(), std::size_t((n - 2) * (n - 2)));  // the first row (0.5 s off the edge) is cleared
    }
  }
  for (int i = 0; i < 8; ++i) EXPECT_EQ(hit[std::size_t(i)], 1) << "corner " << i;
  cc.build();
  // Points near an edge (outside the cube, diagonally off it) land on the edge; points near
  // a face land on its plane; both to 1e-9 (exact lines and planes).
  for (int a = 0; a < 3; ++a)
    for (double t : {0.2, 0.5, 0.77}) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      V3 x;
      x(a) = t;
      x(b) = -0.02;
      x(c) = 1.03;
      const CellProjection r = cc.project(x);
      ASSERT_EQ(r.status, PointStatus::Ok);
      EXPECT_EQ(r.dim, 1);
      EXPECT_LT(distanceToCubeEdges(r.point), 1e-9);
      EXPECT_NEAR(r.point(a), t, 0.03);
      V3 y;
      y(a) = 1.04;
      y(b) = t;
      y(c) = 0.4;
      const CellProjection f = cc.project(y);
      ASSERT_EQ(f.status, PointStatus::Ok);
      EXPECT_EQ(f.dim, 2);
      EXPECT_NEAR(f.point(a), 1.0, 1e-9);
      EXPECT_NEAR(f.point(b), t, 1e-9);
      EXPECT_NEAR(f.point(c), 0.4, 1e-9);
    }
}

TEST(LabelComplex, LabelsOfDifferentSpacing) {
  // The top face twice as dense as the others: every pair is seeded from its denser label,
  // the cells' supports follow their own spacing, the geometry stays exact.
  const Cloud cloud = cubeCloud(10, 0.0, 1, 5);
  pss::LabelComplexInfo info;
  CellComplex cc = pss::complexFromLabels(cloud.points, cloud.labels, pss::LabelComplexOptions(), &info);
  EXPECT_EQ(info.points, 8);
  EXPECT_EQ(info.curves, 12);
  EXPECT_EQ(info.patches, 6);
  EXPECT_NEAR(info.spacing[5] / info.spacing[0], 0.5, 0.05);
  EXPECT_NEAR(cc.cell(info.patch_cell[5]).h / cc.cell(info.patch_cell[0]).h, 0.5, 0.05);
  for (const pss::Cell& c : cc.cells())
    if (c.dim < 2)
      for (const pss::CellSample& p : c.samples) EXPECT_LT(distanceToCubeEdges(p.position), 1e-9);
  cc.build();
  const CellProjection r = cc.project(V3(0.3, 1.02, 1.02));  // by the top face's edge y = 1
  ASSERT_EQ(r.status, PointStatus::Ok);
  EXPECT_EQ(r.dim, 1);
  EXPECT_LT(distanceToCubeEdges(r.point), 1e-9);
}

TEST(LabelComplex, NoisyCubeCornersEdgesAndNormalJump) {
  const int n = 16;
  const double s = 1.0 / n, sigma = 0.2 * s;
  const Cloud cloud = cubeCloud(n, sigma, 7);
  pss::LabelComplexInfo info;
  CellComplex cc = pss::complexFromLabels(cloud.points, cloud.labels, pss::LabelComplexOptions(), &info);
  std::printf("noisy cube (sigma %.3g): %d points, %d curves, %d patches; %d seeds, %d dropped\n", sigma, info.points,
              info.curves, info.patches, info.seeds, info.seeds_dropped);
  if (info.points != 8)
    for (int i = 0; i < info.points; ++i) {
      const V3 q = cc.cell(i).samples[0].position;
      std::printf("  point %d at %.4f %.4f %.4f, %zu labels\n", i, q.x(), q.y(), q.z(),
                  info.point_labels[std::size_t(i)].size());
    }
  ASSERT_EQ(info.points, 8);
  ASSERT_EQ(info.curves, 12);
  ASSERT_EQ(info.patches, 6);
  // Error budget. A label plane at y is the weighted centroid of the label's points in
  // support h = 2.5 x 1.12 s and the weighted mean of their PCA normals (k = 10 neighbours
  // within ~1.8 s, each tilted by ~sigma sqrt(12) / (1.8 s sqrt(10)) = 0.12 rad). By an edge
  // the support is a half disc of ~12 points, poly4 weights leave n_eff ~ 0.36 x 12 ~ 4
  // (a quarter disc at a corner: ~2): offset ~sigma / sqrt(n_eff) = 0.5 sigma, tilt
  // ~0.06 rad over a lever of ~h / 2 = 1.4 s, another ~0.4 sigma. An edge point comes from
  // two orthogonal planes (~0.9 sigma), a corner from three with n_eff ~2 (~1.2 sigma). The
  // worst of ~150 curve samples (~3 standard deviations) and of 24 corner coordinates
  // (~3.5, with margin for the correlation of neighbouring fits): curve samples 3 sigma,
  // corners 5 sigma, the mean curve error below 1 sigma.
  double worst_corner = 0.0, worst_edge = 0.0, sum_edge = 0.0;
  int n_edge = 0;
  for (const pss::Cell& c : cc.cells()) {
    if (c.dim == 0) {
      double best = 1e300;
      for (int i = 0; i < 8; ++i) best = std::min(best, (c.samples[0].position - cubeCorner(i)).norm());
      worst_corner = std::max(worst_corner, best);
    }
    if (c.dim == 1)
      for (const pss::CellSample& p : c.samples) {
        const double d = distanceToCubeEdges(p.position);
        worst_edge = std::max(worst_edge, d);
        sum_edge += d;
        ++n_edge;
      }
  }
  std::printf(
      "noisy cube: corner error max %.3g sigma, curve sample error max %.3g sigma, mean %.3g sigma (%d samples)\n",
      worst_corner / sigma, worst_edge / sigma, sum_edge / n_edge / sigma, n_edge);
  EXPECT_LT(worst_corner, 5.0 * sigma);
  EXPECT_LT(worst_edge, 3.0 * sigma);
  EXPECT_LT(sum_edge / n_edge, 1.0 * sigma);
  cc.build();
  // The normal jump across each edge: points 3 spacings off the middle of the edge on
  // either face project onto the two patches, whose normals come from the covariance of
  // ~20 samples (full disc, patch samples start 1.5 s off the edge): tilt ~sigma sqrt(12) /
  // (h sqrt(n_eff ~ 7)) = 0.2 x 3.5 / (2.8 x 2.6) = 0.1 rad rms per patch along one axis,
  // so the angle is 90 deg to within ~6 deg rms of the pair; 12 edges, 90 +- 15 deg.
  double worst_jump = 0.0;
  for (int a = 0; a < 3; ++a)
    for (int u = 0; u < 2; ++u)
      for (int v = 0; v < 2; ++v) {
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        V3 e;  // the middle of the edge along a at (b, c) = (u, v)
        e(a) = 0.5;
        e(b) = u;
        e(c) = v;
        V3 on_b = e, on_c = e;  // 3 spacings into the faces b = u and c = v
        on_c(b) += (u == 0 ? 3.0 : -3.0) * s;
        on_b(c) += (v == 0 ? 3.0 : -3.0) * s;
        const CellProjection pb = cc.project(on_b), pc = cc.project(on_c);
        ASSERT_EQ(pb.status, PointStatus::Ok);
        ASSERT_EQ(pc.status, PointStatus::Ok);
        ASSERT_EQ(pb.dim, 2);
        ASSERT_EQ(pc.dim, 2);
        const double deg = std::acos(std::min(1.0, std::abs(pb.normal.dot(pc.normal)))) * 180.0 / kPi;
        worst_jump = std::max(worst_jump, std::abs(deg - 90.0));
      }
  std::printf("noisy cube: normal jump across the edges within %.3g deg of 90\n", worst_jump);
  EXPECT_LT(worst_jump, 15.0);
}

/** The cylinder x^2 + y^2 = R^2, 0 <= z <= H: side (label 0) on an m x k grid of angle and
 *  height, top (1) and bottom (2) on square grids of step ~2 pi R / m inside the circle. */
Cloud cylinderCloud(double R, double H, int m) {
  std::vector<V3> p, nn;
  std::vector<int> l;
  const double step = 2.0 * kPi * R / m;
  const int k = std::max(2, int(std::lround(H / step)));
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < m; ++i) {
      const double phi = 2.0 * kPi * (i + 0.5 * (j % 2)) / m;
      p.push_back(V3(R * std::cos(phi), R * std::sin(phi), H * (j + 0.5) / k));
      nn.push_back(V3(std::cos(phi), std::sin(phi), 0.0));
      l.push_back(0);
    }
  const int g = int(std::ceil(R / step));
  for (int cap = 0; cap < 2; ++cap)
    for (int i = -g; i <= g; ++i)
      for (int j = -g; j <= g; ++j) {
        const double x = (i + 0.25) * step, y = (j + 0.25) * step;
        if (std::hypot(x, y) > R - 0.5 * step) continue;
        p.push_back(V3(x, y, cap == 0 ? H : 0.0));
        nn.push_back(V3(0.0, 0.0, cap == 0 ? 1.0 : -1.0));
        l.push_back(1 + cap);
      }
  return fromLists(p, l, nn);
}

TEST(LabelComplex, CylinderHasTwoClosedCirclesAtTheBiasedRadius) {
  const double R = 1.0, H = 1.0;
  const Cloud cloud = cylinderCloud(R, H, 64);
  // The circles are the caps' planes (exact) cut with the side's point set surface, whose
  // zero set is shifted inwards by the MLS bias (math.md section 2): poly4 of support h on a
  // cylinder, delta = kappa m_u / 2 with the circumferential second moment m_u = h^2 / 12,
  // r* = R - h^2 / (24 R). At the cap the side's support is a half disc (v >= 0 along the
  // axis, u around), but the bias stays the same: the weights depend on rho only, so the
  // u-moments of the half disc are those of the full disc (the centroid's radial offset is
  // kappa m_u / 2 again), and with the true normals the normal field sum w_i n_i n_i^T is
  // radial at the query point by the u -> -u symmetry (no tilt; the centroid's shift along
  // the axis does not enter n^T (c - x)). The sampling is discrete (h spans ~2.5 spacings):
  // within 10 % of delta on the mean, 20 % per sample.
  // With estimated normals the PCA normals of the boundary rows tilt towards the axis (their
  // neighbours are one-sided in v): the zero set moves further in, bounded here by 2 delta.
  for (const bool given : {true, false}) {
    pss::LabelComplexInfo info;
    CellComplex cc =
        given ? pss::complexFromLabels(cloud.points, cloud.labels, cloud.normals, pss::LabelComplexOptions(), &info)
              : pss::complexFromLabels(cloud.points, cloud.labels, pss::LabelComplexOptions(), &info);
    std::printf("cylinder (%s normals): %d points, %d curves, %d patches; spacing side %.4g, caps %.4g %.4g\n",
                given ? "given" : "estimated", info.points, info.curves, info.patches, info.spacing[0], info.spacing[1],
                info.spacing[2]);
    EXPECT_EQ(info.points, 0);
    ASSERT_EQ(info.curves, 2);
    EXPECT_EQ(info.patches, 3);
    const double h = cc.cell(info.patch_cell[0]).h;
    const double delta = h * h / (24.0 * R);
    for (const pss::Cell& c : cc.cells()) {
      if (c.dim != 1) continue;
      EXPECT_TRUE(c.closed);
      EXPECT_TRUE(c.boundary.empty());
      EXPECT_GE(c.samples.size(), 40u);
      double sum = 0.0, lo = 1e300, hi = 0.0;
      const double z = c.samples[0].position.z();
      for (const pss::CellSample& p : c.samples) {
        const double r = std::hypot(p.position.x(), p.position.y());
        sum += r;
        lo = std::min(lo, r);
        hi = std::max(hi, r);
        EXPECT_NEAR(p.position.z(), z, 1e-9);  // on the cap's plane
      }
      const double mean = sum / double(c.samples.size());
      std::printf("  circle at z = %.3g: %zu samples, radius mean %.5f (min %.5f max %.5f); r* = %.5f (delta %.4g)\n",
                  std::abs(z), c.samples.size(), mean, lo, hi, R - delta, delta);
      EXPECT_TRUE(std::abs(z) < 1e-9 || std::abs(z - H) < 1e-9);
      if (given) {
        EXPECT_NEAR(mean, R - delta, 0.1 * delta);
        EXPECT_NEAR(lo, R - delta, 0.2 * delta);
        EXPECT_NEAR(hi, R - delta, 0.2 * delta);
      } else {
        EXPECT_GT(lo, R - 2.0 * delta);
        EXPECT_LT(hi, R);
      }
    }
    for (int l = 0; l < 3; ++l) EXPECT_EQ(cc.cell(info.patch_cell[std::size_t(l)]).boundary.size(), l == 0 ? 2u : 1u);
    cc.build();
    const CellProjection top = cc.project(V3(0.2, 0.1, H + 0.03));
    ASSERT_EQ(top.status, PointStatus::Ok);
    EXPECT_EQ(top.dim, 2);
    EXPECT_NEAR(top.point.z(), H, 1e-9);
  }
}

double segmentDistance(const V3& x, const V3& a, const V3& b) {
  const V3 d = b - a;
  const double t = std::clamp((x - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (x - (a + t * d)).norm();
}

TEST(LabelComplex, FandiskLabelledByItsMeshPatches) {
  const pss::io::TriangleMesh m = pss::io::loadTriangleMesh(std::string(PSS_DATA_DIR) + "/fandisk.off");
  pss::MeshComplexInfo mi;
  const CellComplex mc = pss::complexFromMesh(m.vertices, m.triangles, pss::MeshComplexOptions(), &mi);
  // Every vertex gets the patch of one of its faces (the last one listing it): a vertex on a
  // sharp edge belongs to one of the two patches, as in a segmented scan.
  std::vector<int> labels(std::size_t(m.vertices.cols()), -1);
  for (Eigen::Index f = 0; f < m.triangles.cols(); ++f)
    for (int k = 0; k < 3; ++k) labels[std::size_t(m.triangles(k, f))] = mi.face_cell[std::size_t(f)];
  double mean_edge = 0.0;
  for (Eigen::Index f = 0; f < m.triangles.cols(); ++f)
    for (int k = 0; k < 3; ++k)
      mean_edge += (m.vertices.col(m.triangles(k, f)) - m.vertices.col(m.triangles((k + 1) % 3, f))).norm();
  mean_edge /= 3.0 * double(m.triangles.cols());
  pss::LabelComplexInfo info;
  const auto t0 = std::chrono::steady_clock::now();
  CellComplex cc = pss::complexFromLabels(m.vertices, labels, pss::LabelComplexOptions(), &info);
  const double build_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "fandisk from labels: %d points, %d curves, %d patches (mesh: %d / %d / %d) in %.0f ms; %d seeds, %d dropped\n",
      info.points, info.curves, info.patches, mi.points, mi.curves, mi.patches, build_ms, info.seeds,
      info.seeds_dropped);
  // Measured: 21 / 31 / 12 against the mesh's 22 / 32 / 12. The one difference: the mesh's
  // crease between the curved bottom and the flat side turns twice by more than 60 degrees
  // (its 0-cells at (0.46, 0.225, -0.08) and (0.46, 0.164, -0.5)); the fitted curve turns
  // sharply enough at the second only (a kink 0-cell 0.9 mean edges from the mesh's vertex),
  // the first, where the flat side narrows to a sliver ~1.5 mean edges wide, is rounded over
  // the chords of two curve samples. The seeds dropped are pairs of nearly parallel sheets
  // within meet_distance that do not intersect there (the iteration runs off).
  EXPECT_EQ(info.patches, mi.patches);
  EXPECT_NEAR(info.points, mi.points, 2);
  EXPECT_NEAR(info.curves, mi.curves, 2);
  // Curve samples and 0-cells against the mesh's sharp edges.
  std::vector<double> d;
  for (const pss::Cell& c : cc.cells()) {
    if (c.dim > 1) continue;
    for (const pss::CellSample& p : c.samples) {
      double best = 1e300;
      for (const auto& e : mi.sharp_edges)
        best = std::min(best, segmentDistance(p.position, m.vertices.col(e[0]), m.vertices.col(e[1])));
      d.push_back(best / mean_edge);
    }
  }
  std::sort(d.begin(), d.end());
  std::printf(
      "fandisk: %zu curve and point samples; distance to the sharp edges / mean edge %.4g: median %.3g, 95%% %.3g, "
      "max %.3g\n",
      d.size(), mean_edge, d[d.size() / 2], d[d.size() * 95 / 100], d.back());
  // Measured: median 0.013, 95 % 0.073, max 0.27 (by the sliver above). The mesh's creases
  // are polylines of its vertices, the fitted curves the intersections of the MLS fits of the
  // two sides (bias of the curved patches, chords of the polyline): a few hundredths of an
  // edge apart.
  EXPECT_LT(d[d.size() / 2], 0.05);
  EXPECT_LT(d[d.size() * 95 / 100], 0.2);
  EXPECT_LT(d.back(), 0.6);
  // Corners where three labels meet lie on mesh corners.
  std::vector<double> dc;
  for (int i = 0; i < info.points; ++i) {
    if (info.point_labels[std::size_t(i)].size() < 3) continue;
    double best = 1e300;
    for (int j = 0; j < mi.points; ++j)
      best = std::min(best, (cc.cell(i).samples[0].position - mc.cell(j).samples[0].position).norm());
    dc.push_back(best / mean_edge);
  }
  std::sort(dc.begin(), dc.end());
  std::printf("fandisk: %zu triple points; distance to the nearest mesh corner / mean edge: median %.3g, max %.3g\n",
              dc.size(), dc[dc.size() / 2], dc.back());
  EXPECT_LT(dc[dc.size() / 2], 0.05);  // measured 0.015
  EXPECT_LT(dc.back(), 0.3);           // measured 0.096
  // The complex builds and reproduces the vertices: every 4th projected.
  cc.build();
  Eigen::Matrix3Xd q(3, (m.vertices.cols() + 3) / 4);
  for (Eigen::Index i = 0; i < q.cols(); ++i) q.col(i) = m.vertices.col(4 * i);
  const std::vector<CellProjection> r = cc.projectPoints(q);
  std::vector<double> err;
  int failed = 0;
  for (Eigen::Index i = 0; i < q.cols(); ++i) {
    if (r[std::size_t(i)].status != PointStatus::Ok) {
      ++failed;
      continue;
    }
    err.push_back((r[std::size_t(i)].point - q.col(i)).norm() / mean_edge);
  }
  std::sort(err.begin(), err.end());
  std::printf("fandisk: %ld vertices projected, %d failed; |P(v) - v| / mean edge: median %.3g, 99%% %.3g, max %.3g\n",
              long(q.cols()), failed, err[err.size() / 2], err[err.size() * 99 / 100], err.back());
  EXPECT_LE(failed * 100, int(q.cols()));
  EXPECT_LT(err[err.size() / 2], 0.02);
  EXPECT_LT(err[err.size() * 99 / 100], 0.5);
}

TEST(LabelComplex, SmoothingCleansMislabelledPointsNearTheEdges) {
  // A segmentation's noise: 20 % of the points within 1.6 spacings of an edge take the label
  // of the face across it.
  const int n = 20;
  Cloud cloud = cubeCloud(n);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int swapped = 0;
  for (Eigen::Index i = 0; i < cloud.points.cols(); ++i) {
    const V3 p = cloud.points.col(i);
    const int a = cloud.labels[std::size_t(i)] / 2;
    double best = 1e300;
    int other = -1;
    for (int b : {(a + 1) % 3, (a + 2) % 3})
      for (int w = 0; w < 2; ++w)
        if (std::abs(p(b) - w) < best) {
          best = std::abs(p(b) - w);
          other = 2 * b + w;
        }
    if (best < 1.6 / n && u(rng) < 0.2) {
      cloud.labels[std::size_t(i)] = other;
      ++swapped;
    }
  }
  pss::LabelComplexOptions o;
  pss::LabelComplexInfo raw, smooth;
  const CellComplex a = pss::complexFromLabels(cloud.points, cloud.labels, o, &raw);
  o.smoothing_passes = 2;
  const CellComplex b = pss::complexFromLabels(cloud.points, cloud.labels, o, &smooth);
  auto worst = [](const CellComplex& cc) {
    double e = 0.0;
    for (const pss::Cell& c : cc.cells())
      if (c.dim < 2)
        for (const pss::CellSample& p : c.samples) e = std::max(e, distanceToCubeEdges(p.position));
    return e;
  };
  std::printf(
      "%d of %ld labels swapped by an edge: without smoothing %d / %d / %d cells, curve error max %.3g s; "
      "2 passes (%d changed): %d / %d / %d, curve error max %.3g s\n",
      swapped, long(cloud.points.cols()), raw.points, raw.curves, raw.patches, worst(a) * n, smooth.relabelled,
      smooth.points, smooth.curves, smooth.patches, worst(b) * n);
  EXPECT_EQ(smooth.points, 8);
  EXPECT_EQ(smooth.curves, 12);
  EXPECT_EQ(smooth.patches, 6);
  EXPECT_GT(smooth.relabelled, swapped / 2);
  // The topology is restored, not the exact geometry: the mislabelled points the vote leaves
  // (and the correct ones it flips next to them, near the crease the first rows of both faces
  // are each other's nearest neighbours) lie up to 1.5 s off their label's plane and pull its
  // fit; measured: curve samples within 1.3 s of the edges (without smoothing 1.4 s, and
  // spurious cells). Bound 2 s (the band's width plus half a spacing).
  EXPECT_LT(worst(b) * n, 2.0);
  // The clean cube is left alone.
  pss::LabelComplexInfo clean;
  pss::complexFromLabels(cubeCloud(n).points, cubeCloud(n).labels, o, &clean);
  EXPECT_EQ(clean.relabelled, 0);
}

TEST(LabelComplex, SameComplexForAnyThreadCount) {
  // 64 x 64 per face: the per-label and per-seed loops run in parallel (from 4096 items).
  const Cloud cloud = cubeCloud(64, 0.2 / 64, 3);
  pss::LabelComplexOptions o1, o2;
  o1.smoothing_passes = o2.smoothing_passes = 1;
  o1.threads = 1;
  o2.threads = 2;
  const CellComplex a = pss::complexFromLabels(cloud.points, cloud.labels, o1);
  const CellComplex b = pss::complexFromLabels(cloud.points, cloud.labels, o2);
  ASSERT_EQ(a.size(), b.size());
  for (int i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.cell(i).samples.size(), b.cell(i).samples.size()) << "cell " << i;
    EXPECT_EQ(a.cell(i).h, b.cell(i).h);
    EXPECT_EQ(a.cell(i).boundary, b.cell(i).boundary);
    for (std::size_t k = 0; k < a.cell(i).samples.size(); ++k) {
      EXPECT_EQ(a.cell(i).samples[k].position, b.cell(i).samples[k].position);
      EXPECT_EQ(a.cell(i).samples[k].normal, b.cell(i).samples[k].normal);
    }
  }
}

TEST(LabelComplex, PclCloudsWithLabelsAndNormals) {
  const Cloud cube = cubeCloud(10);
  pcl::PointCloud<pcl::PointXYZL> xyzl;
  pcl::PointCloud<pcl::PointXYZLNormal> withNormals;
  for (Eigen::Index i = 0; i < cube.points.cols(); ++i) {
    pcl::PointXYZL p;
    p.getVector3fMap() = cube.points.col(i).cast<float>();
    p.label = std::uint32_t(cube.labels[std::size_t(i)]);
    xyzl.push_back(p);
    pcl::PointXYZLNormal q;
    q.getVector3fMap() = p.getVector3fMap();
    q.getNormalVector3fMap() = cube.normals.col(i).cast<float>();
    q.label = p.label;
    withNormals.push_back(q);
  }
  for (int variant = 0; variant < 2; ++variant) {
    pss::LabelComplexInfo info;
    CellComplex cc = variant == 0 ? pss::complexFromLabels(xyzl, pss::LabelComplexOptions(), &info)
                                  : pss::complexFromLabels(withNormals, pss::LabelComplexOptions(), &info);
    EXPECT_EQ(info.points, 8);
    EXPECT_EQ(info.curves, 12);
    EXPECT_EQ(info.patches, 6);
    EXPECT_EQ(info.labels, (std::vector<int>{0, 1, 2, 3, 4, 5}));
    // Float coordinates of grid points: the planes are exact to float rounding.
    for (int i = 0; i < info.points; ++i) {
      double best = 1e300;
      for (int k = 0; k < 8; ++k) best = std::min(best, (cc.cell(i).samples[0].position - cubeCorner(k)).norm());
      EXPECT_LT(best, 1e-6);
    }
    // The patch samples carry the normals: the given ones, or estimated ones along them.
    const pss::Cell& top = cc.cell(info.patch_cell[5]);
    for (const pss::CellSample& p : top.samples) EXPECT_NEAR(std::abs(p.normal.z()), 1.0, 1e-6);
  }
}

TEST(LabelComplex, BadInputNamesTheProblem) {
  const Cloud cube = cubeCloud(6);
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const pss::InvalidInputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const pss::LabelComplexOptions o;
  std::vector<int> short_labels(cube.labels.begin(), cube.labels.end() - 1);
  EXPECT_NE(message([&] { pss::complexFromLabels(cube.points, short_labels, o); }).find("labels for"),
            std::string::npos);
  Eigen::Matrix3Xd bad = cube.points;
  bad(1, 17) = std::nan("");
  EXPECT_NE(message([&] { pss::complexFromLabels(bad, cube.labels, o); }).find("point 17 is not finite"),
            std::string::npos);
  std::vector<int> one(cube.labels.size(), 3);
  EXPECT_NE(message([&] { pss::complexFromLabels(cube.points, one, o); }).find("single label (3)"), std::string::npos);
  std::vector<int> few = cube.labels;
  for (int i = 0; i < 5; ++i) few[std::size_t(i)] = 42;
  EXPECT_NE(message([&] { pss::complexFromLabels(cube.points, few, o); }).find("label 42 has 5 points"),
            std::string::npos);
  Eigen::Matrix3Xd normals = cube.normals;
  EXPECT_NE(message([&] {
              pss::complexFromLabels(cube.points, cube.labels, Eigen::Matrix3Xd(normals.leftCols(4)), o);
            }).find("4 normals for"),
            std::string::npos);
  normals.col(3).setZero();
  EXPECT_NE(message([&] { pss::complexFromLabels(cube.points, cube.labels, normals, o); }).find("normal 3 is zero"),
            std::string::npos);
  pss::LabelComplexOptions bo;
  bo.h_factor = -1.0;
  EXPECT_NE(message([&] { pss::complexFromLabels(cube.points, cube.labels, bo); }).find("h_factor"), std::string::npos);
  bo = o;
  bo.k_neighbors = 2;
  EXPECT_NE(message([&] { pss::complexFromLabels(cube.points, cube.labels, bo); }).find("k_neighbors"),
            std::string::npos);
  bo = o;
  bo.min_crease_angle_deg = 95.0;
  EXPECT_NE(message([&] { pss::complexFromLabels(cube.points, cube.labels, bo); }).find("min_crease_angle_deg"),
            std::string::npos);
  EXPECT_NE(message([&] { pss::complexFromLabels(Eigen::Matrix3Xd(3, 0), std::vector<int>(), o); }).find("no points"),
            std::string::npos);
  // Given normals and the Eigen label vector give the same complex as estimated normals on this exact cube.
  pss::LabelComplexInfo a, b;
  const Eigen::VectorXi lv = Eigen::Map<const Eigen::VectorXi>(cube.labels.data(), Eigen::Index(cube.labels.size()));
  pss::complexFromLabels(cube.points, cube.labels, o, &a);
  pss::complexFromLabels(cube.points, lv, cube.normals, o, &b);
  EXPECT_EQ(a.points, 8);
  EXPECT_EQ(b.points, 8);
  EXPECT_EQ(a.curves, b.curves);
}

}  // namespace
