// Unit tests of pss::tiles::knnRanksOfTile and ellipsoidsOfTile (tile_ellipsoids.h): on a
// synthetic terrain cut into tiles by hand, every interior ellipsoid equals that of the whole
// cloud's estimation (pss::estimateCovarianceEllipsoids) bit for bit once the halo checks
// pass; the checks ask for more where the halo is too small; a far outlier (a reverse
// neighbour of points tiles away) is only right with the support halos.
#include <pss/common/ellipsoid.h>
#include <pss/common/exceptions.h>
#include <pss/common/morton.h>
#include <pss/common/neighbor_graph.h>
#include <pss/ellipsoids/covariance_ellipsoid_pipeline.h>
#include <pss/tiles/tile_ellipsoids.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace {

using pss::tiles::NeighborRank;
using pss::tiles::TilePoint;

/** A jittered 1 m grid of 36 x 28 over z = 2 sin(x / 7) cos(y / 5) with noise, a flat roof,
 *  coordinates rounded to 1 cm (many equal distances), UTM-like offsets, analytic normals, and
 *  one outlier 9 m left of the grid whose k nearest are points of the left edge. */
std::vector<TilePoint> terrain() {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::vector<TilePoint> c;
  auto q = [](double v) { return std::round(v * 100.0) / 100.0; };
  for (int j = 0; j < 28; ++j)
    for (int i = 0; i < 36; ++i) {
      const double x = i + jitter(rng), y = j + jitter(rng);
      double z = 2.0 * std::sin(x / 7.0) * std::cos(y / 5.0) + noise(rng);
      Eigen::Vector3d n(-2.0 / 7.0 * std::cos(x / 7.0) * std::cos(y / 5.0), 2.0 / 5.0 * std::sin(x / 7.0) * std::sin(y / 5.0), 1.0);
      if (x > 10 && x < 18 && y > 8 && y < 16) z = 6.0 + noise(rng), n = Eigen::Vector3d(0, 0, 1);
      n.normalize();
      TilePoint p;
      p.index = c.size();
      p.x = static_cast<float>(500000.0 + q(x)), p.y = static_cast<float>(4000.0 + q(y)), p.z = static_cast<float>(100.0 + q(z));
      p.nx = static_cast<float>(n.x()), p.ny = static_cast<float>(n.y()), p.nz = static_cast<float>(n.z());
      c.push_back(p);
    }
  TilePoint o;
  o.index = c.size();
  o.x = 500000.0f - 9.0f, o.y = 4013.5f, o.z = 100.0f;
  o.nx = 0.f, o.ny = 0.f, o.nz = 1.f;
  c.push_back(o);
  return c;
}

pss::tiles::CloudSummary summaryOf(const std::vector<TilePoint>& c) {
  pss::tiles::CloudSummary s;
  s.points = s.finite = c.size();
  s.lo = s.hi = Eigen::Vector3d(c[0].x, c[0].y, c[0].z);
  for (const TilePoint& p : c) {
    s.lo = s.lo.cwiseMin(Eigen::Vector3d(p.x, p.y, p.z));
    s.hi = s.hi.cwiseMax(Eigen::Vector3d(p.x, p.y, p.z));
  }
  return s;
}

/** Tile \a t of halo \a h as bucketPoints cuts it: plain (radius < 0: the points within h), or
 *  with support halos of the radii \a kth (the points whose kth reaches within h). */
std::vector<TilePoint> cut(const std::vector<TilePoint>& c, const pss::tiles::TileGrid& g, int t, double h,
                           const std::vector<double>* kth) {
  std::vector<TilePoint> out;
  for (const TilePoint& p : c) {
    const bool own = g.tileOf(p.x, p.y) == t;
    const double extra = kth ? (*kth)[p.index] * (1.0 + 1e-6) : 0.0;
    if (!own && !g.loads(t, h + extra, p.x, p.y)) continue;
    TilePoint q = p;
    q.interior = own ? 1u : 0u;
    q.radius = kth ? (*kth)[p.index] : 0.0;
    out.push_back(q);
  }
  return out;
}

/** The 15 fields of a record as bits. */
std::vector<std::uint32_t> bits(const pss::PointEllipsoid& p) {
  const float f[15] = {p.x, p.y, p.z, p.normal_x, p.normal_y, p.normal_z, p.t1_x, p.t1_y, p.t1_z,
                       p.t2_x, p.t2_y, p.t2_z, p.a1, p.a2, p.a3};
  std::vector<std::uint32_t> b(15);
  std::memcpy(b.data(), f, sizeof f);
  return b;
}

/** The whole cloud's records, as CovarianceEllipsoidEstimation writes them. */
std::vector<pss::PointEllipsoid> wholeCloud(const std::vector<TilePoint>& c, int k, const pss::CovarianceEllipsoidOptions& o,
                                            bool normals) {
  std::vector<Eigen::Vector3d> pos, nrm;
  for (const TilePoint& p : c) {
    pos.emplace_back(p.x, p.y, p.z);
    if (normals) nrm.emplace_back(p.nx, p.ny, p.nz);
  }
  const std::vector<pss::EllipsoidEstimate> est = pss::estimateCovarianceEllipsoids(pos, nrm, k, o);
  std::vector<pss::PointEllipsoid> out(est.size());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < est.size(); ++i) {
    pss::PointEllipsoid& q = out[i];
    if (est[i].status == pss::EllipsoidStatus::Degenerate) {
      q.x = q.y = q.z = q.normal_x = q.normal_y = q.normal_z = nan;
      q.t1_x = q.t1_y = q.t1_z = q.t2_x = q.t2_y = q.t2_z = q.a1 = q.a2 = q.a3 = nan;
    } else {
      q = pss::toPointEllipsoid(est[i].ellipsoid);
    }
  }
  return out;
}

struct Passes {
  std::vector<double> kth;
  std::vector<NeighborRank> last;
  int widened1 = 0, widened2 = 0;  // tiles whose halo check asked for more
  std::size_t compared = 0, differing = 0;
};

/** Both passes over every tile of edge \a size, halos widened as the checks ask; every
 *  interior result compared with \a whole. \a support false: pass 2 on plain halos (wrong). */
Passes tiled(const std::vector<TilePoint>& c, double size, const pss::tiles::TileEllipsoidSettings& st,
             const std::vector<pss::PointEllipsoid>& whole, bool support = true) {
  const pss::tiles::CloudSummary s = summaryOf(c);
  const pss::tiles::TileGrid g = pss::tiles::TileGrid::cover(s.lo, s.hi, size);
  Passes r;
  r.kth.assign(c.size(), -1.0);
  r.last.assign(c.size(), NeighborRank());
  std::vector<double> halo1(g.count(), 0.25);
  for (int t = 0; t < g.count(); ++t) {
    for (int pass = 0;; ++pass) {
      EXPECT_LT(pass, 20);
      const auto res = pss::tiles::knnRanksOfTile(cut(c, g, t, halo1[t], nullptr), g, t, halo1[t], st.k, s, st.options.threads);
      if (res.needed_halo > halo1[t]) {
        halo1[t] = std::max(res.needed_halo * 1.05, halo1[t] * 1.25);
        ++r.widened1;
        continue;
      }
      for (std::size_t a = 0; a < res.index.size(); ++a) r.kth[res.index[a]] = res.kth[a], r.last[res.index[a]] = res.last[a];
      break;
    }
  }
  for (double d : r.kth) EXPECT_GE(d, 0.0) << "every point owned once";
  for (int t = 0; t < g.count(); ++t) {
    for (double h = 0.0;;) {
      const std::vector<TilePoint> pts = cut(c, g, t, h, support ? &r.kth : nullptr);
      std::vector<NeighborRank> ranks;
      for (const TilePoint& p : pts) ranks.push_back(r.last[p.index]);
      std::vector<TilePoint> with_radii = pts;
      for (TilePoint& p : with_radii) p.radius = r.kth[p.index];
      const auto res = pss::tiles::ellipsoidsOfTile(with_radii, ranks, g, t, h, st, s);
      if (res.needed_halo > h) {
        EXPECT_TRUE(res.points.empty()) << "no results from a tile that is not exact";
        h = res.needed_halo * 1.05;
        ++r.widened2;
        continue;
      }
      for (std::size_t a = 0; a < res.index.size(); ++a) {
        ++r.compared;
        if (bits(res.points[a]) != bits(whole[res.index[a]])) ++r.differing;
      }
      break;
    }
  }
  return r;
}

TEST(TileEllipsoidsTest, KthRanksEqualTheWholeCloudsNeighbourSearch) {
  const std::vector<TilePoint> c = terrain();
  const int k = 12;
  std::vector<Eigen::Vector3d> pos;
  for (const TilePoint& p : c) pos.emplace_back(p.x, p.y, p.z);
  const pss::NeighborGraph whole = pss::kNearestNeighborGraph(pos, k, 2);
  pss::tiles::TileEllipsoidSettings st;
  st.k = k;
  st.options.threads = 1;
  const Passes r = tiled(c, 5.0, st, wholeCloud(c, k, st.options, false));
  EXPECT_GT(r.widened1, 0) << "the first halo (0.25) is too small for some tile";
  const pss::tiles::CloudSummary s = summaryOf(c);
  const double fine = std::max((s.hi - s.lo).maxCoeff(), 1e-300) / 1048576.0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    // The last of the whole cloud's list is the point of the rank found per tile.
    const int j = whole.begin(i)[k - 1];
    EXPECT_EQ(r.last[i].index, static_cast<std::uint64_t>(j)) << i;
    EXPECT_EQ(r.last[i].morton, pss::mortonKey(pos[j], s.lo, fine)) << i;
    double d = 0.0;
    for (const int* q = whole.begin(i); q != whole.end(i); ++q) d = std::max(d, (pos[*q] - pos[i]).norm());
    EXPECT_EQ(r.kth[i], d) << i;
  }
}

TEST(TileEllipsoidsTest, InteriorEllipsoidsEqualTheWholeCloudsBitForBit) {
  const std::vector<TilePoint> c = terrain();
  struct Case {
    double size;
    int k;
    int sectors;
    bool symmetrize, normals;
  };
  for (const Case cs : {Case{4.0, 16, 8, true, true}, Case{2.5, 10, 0, true, false}, Case{7.0, 16, 0, false, true},
                        Case{100.0, 8, 6, true, true}}) {
    pss::tiles::TileEllipsoidSettings st;
    st.k = cs.k;
    st.options.sectors = cs.sectors;
    st.options.symmetrize = cs.symmetrize;
    st.options.orient = false;  // no propagation: by the normals or not at all
    st.options.threads = 1;
    st.reference_normals = cs.normals;
    const std::vector<pss::PointEllipsoid> whole = wholeCloud(c, cs.k, st.options, cs.normals);
    const Passes r = tiled(c, cs.size, st, whole);
    EXPECT_EQ(r.compared, c.size()) << "tile " << cs.size;
    EXPECT_EQ(r.differing, 0u) << "tile " << cs.size << " k " << cs.k;
    if (cs.size < 10.0) EXPECT_GT(r.widened2, 0) << "halo 0 is too small for some tile of " << cs.size;
  }
}

TEST(TileEllipsoidsTest, ExactOnALatticeFullOfTies) {
  // A cubic lattice: the 8 nearest end inside a shell of 12 equal distances for every point,
  // so the tiles' lists are cut in ties everywhere (longer lists, not a scan per point).
  std::vector<TilePoint> c;
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j)
      for (int l = 0; l < 10; ++l) {
        TilePoint p;
        p.index = c.size();
        p.x = 100.0f + 0.5f * i, p.y = 200.0f + 0.5f * j, p.z = 0.5f * l;
        p.nx = 0.f, p.ny = 0.f, p.nz = 1.f;
        c.push_back(p);
      }
  pss::tiles::TileEllipsoidSettings st;
  st.k = 8;
  st.options.orient = false;
  st.options.threads = 1;
  const Passes r = tiled(c, 1.6, st, wholeCloud(c, st.k, st.options, false));
  EXPECT_EQ(r.compared, c.size());
  EXPECT_EQ(r.differing, 0u);
}

TEST(TileEllipsoidsTest, ReverseNeighboursNeedTheSupportHalos) {
  // The outlier is a neighbour of edge points (they are among its k nearest) from tiles away:
  // with plain halos their N_i lack it, and the halo check cannot see that (the precondition
  // of ellipsoidsOfTile: cut with support halos).
  const std::vector<TilePoint> c = terrain();
  pss::tiles::TileEllipsoidSettings st;
  st.k = 10;
  st.options.orient = false;
  st.options.threads = 1;
  const std::vector<pss::PointEllipsoid> whole = wholeCloud(c, st.k, st.options, false);
  EXPECT_EQ(tiled(c, 3.0, st, whole, true).differing, 0u);
  EXPECT_GT(tiled(c, 3.0, st, whole, false).differing, 0u);
}

TEST(TileEllipsoidsTest, BadRanksAndSizesAreRefused) {
  const std::vector<TilePoint> c = terrain();
  const pss::tiles::CloudSummary s = summaryOf(c);
  const pss::tiles::TileGrid g = pss::tiles::TileGrid::cover(s.lo, s.hi, 100.0);
  std::vector<TilePoint> all = c;
  for (TilePoint& p : all) p.interior = 1, p.radius = 1.0;
  pss::tiles::TileEllipsoidSettings st;
  EXPECT_THROW(pss::tiles::ellipsoidsOfTile(all, std::vector<NeighborRank>(3), g, 0, 0.0, st, s), pss::InvalidInputError);
  // Ranks of nothing (all zero): no point has k neighbours up to them.
  EXPECT_THROW(pss::tiles::ellipsoidsOfTile(all, std::vector<NeighborRank>(all.size()), g, 0, 0.0, st, s),
               pss::InvalidInputError);
  EXPECT_THROW(pss::tiles::knnRanksOfTile(all, g, 0, 0.0, 0, s), pss::InvalidInputError);
  EXPECT_THROW(pss::tiles::knnRanksOfTile(all, g, 0, 0.0, static_cast<int>(all.size()), s), pss::InvalidInputError);
}

}  // namespace
