// Tests of the floater resampling (seed 8.3.3, math.md section 9).
#include <pss/common/exceptions.h>
#include <pss/floaters/floater_resampler.h>
#include <pss/floaters/floater_resampling.h>
#include <pss/surface/pss_projection.h>
#include <pss/surface/point_set_surface.h>
#include "support/samplers.h"

#include <gtest/gtest.h>
#include <pcl/kdtree/kdtree_flann.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;

/** Nearest-neighbour distance of every point among \a p. */
std::vector<double> nearestDistances(const std::vector<Eigen::Vector3d>& p) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& x : p) c->push_back(pcl::PointXYZ(float(x.x()), float(x.y()), float(x.z())));
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(c);
  std::vector<double> d(p.size());
  pcl::Indices idx(2);
  std::vector<float> d2(2);
  for (std::size_t i = 0; i < p.size(); ++i) {
    tree.nearestKSearch((*c)[i], 2, idx, d2);
    d[i] = (p[idx[1]] - p[i]).norm();
  }
  return d;
}

/** Mean and coefficient of variation of v. */
void meanAndCv(const std::vector<double>& v, double& mean, double& cv) {
  mean = 0.0;
  for (double x : v) mean += x;
  mean /= double(v.size());
  double var = 0.0;
  for (double x : v) var += (x - mean) * (x - mean);
  cv = std::sqrt(var / double(v.size())) / mean;
}

TEST(FloaterResampling, SphereIsEvenlySpacedAtRhoR) {
  const double R = 1.0, rho = 0.1;
  const Cloud c = pss::test::fibonacciSphere(20000, R);
  const pss::PointSetSurface surface(pss::test::globalSamples(c, 0.1));
  pss::FloaterOptions o;
  o.rho = rho;
  o.initial_count = 300;
  const pss::FloaterResult r = pss::resampleFloaters(surface, o);
  const std::vector<double> nn = nearestDistances(r.positions);
  std::vector<double> rel(nn.size());
  for (std::size_t i = 0; i < nn.size(); ++i) rel[i] = nn[i] / r.spacing[i];
  double mean = 0.0, cv = 0.0;
  meanAndCv(rel, mean, cv);
  const double hex = 4.0 * M_PI * R * R / (0.866 * rho * rho * R * R);
  std::printf("sphere: %zu samples (hexagonal packing %.0f) in %d iterations (%s), %.2f s; nn / d mean %.3f, cv %.3f; lfs %.3f..%.3f\n",
              r.positions.size(), hex, r.iterations, pss::toString(r.stop), r.seconds, mean, cv, r.lfs_min, r.lfs_max);
  EXPECT_NEAR(double(r.positions.size()), hex, 0.2 * hex);
  EXPECT_LT(cv, 0.15);
  for (std::size_t i = 0; i < r.positions.size(); ++i) {
    EXPECT_NEAR(r.positions[i].norm(), R, 1e-3);
    EXPECT_GT(r.normals[i].dot(r.positions[i].normalized()), 0.999);
  }
}


// Torus with R >= 2r: k_max = 1/r everywhere (the tube), so the spacing is uniform at rho r.
TEST(FloaterResampling, TorusIsUniformAtRhoR) {
  const double R = 1.0, r = 0.35, rho = 0.3;
  const Cloud c = pss::test::torus(60000, R, r, 0.0, 7);
  const pss::PointSetSurface surface(pss::test::globalSamples(c, 0.06));
  pss::FloaterOptions o;
  o.rho = rho;
  o.initial_count = 500;
  const pss::FloaterResult res = pss::resampleFloaters(surface, o);
  std::vector<double> d(res.spacing);
  std::sort(d.begin(), d.end());
  const std::vector<double> nn = nearestDistances(res.positions);
  std::vector<double> rel(nn.size());
  for (std::size_t i = 0; i < nn.size(); ++i) rel[i] = nn[i] / res.spacing[i];
  double mean = 0.0, cv = 0.0;
  meanAndCv(rel, mean, cv);
  const double area = 4.0 * M_PI * M_PI * R * r, hex = area / (0.866 * rho * rho * r * r);
  std::printf("torus: %zu samples (hexagonal %.0f), %d iterations (%s); spacing %.4f..%.4f (rho r = %.4f); nn / d %.3f, cv %.3f\n",
              res.positions.size(), hex, res.iterations, pss::toString(res.stop), d.front(), d.back(), rho * r, mean, cv);
  // The inner side has k_max = 1/r too (|k1| = 1/r > |k2|): the field is flat up to the
  // curvature estimate's scatter.
  EXPECT_NEAR(d[d.size() / 2], rho * r, 0.1 * rho * r);
  EXPECT_GT(d[d.size() / 20], 0.85 * rho * r);
  EXPECT_LT(d[d.size() * 19 / 20], 1.15 * rho * r);
  EXPECT_NEAR(double(res.positions.size()), hex, 0.2 * hex);
  EXPECT_LT(cv, 0.15);
  for (const auto& x : res.positions) EXPECT_LT(pss::test::torusDistance(x, R, r), 2e-3);
}

// An oblate ellipsoid (1, 1, 0.2): k_max = 25 at the rim, 5 at the poles. The spacing follows
// 1/k_max (denser at the rim), and the lfs field is L-Lipschitz between neighbours.
TEST(FloaterResampling, EllipsoidIsDenserAtTheRimAndLipschitz) {
  const double c_axis = 0.2;
  Cloud c = pss::test::fibonacciSphere(60000, 1.0);
  for (auto& p : c) {
    p.z *= float(c_axis);
    const Eigen::Vector3d n = Eigen::Vector3d(p.x, p.y, p.z / (c_axis * c_axis)).normalized();
    p.normal_x = float(n.x());
    p.normal_y = float(n.y());
    p.normal_z = float(n.z());
  }
  pss::FloaterResampling<pcl::PointNormal> fr;
  fr.setInputCloud(c.makeShared());
  fr.setKSearch(16);
  pss::FloaterOptions o;
  o.rho = 0.5;
  o.initial_count = 1000;
  fr.setOptions(o);
  pcl::PointCloud<pss::PointRadius> out;
  fr.process(out);
  const pss::FloaterResult& res = fr.getResult();
  ASSERT_EQ(out.size(), res.positions.size());
  // Spacing by |z|: near the rim (|z| < 0.02) and near the poles (|z| > 0.19).
  std::vector<double> rim, pole;
  for (std::size_t i = 0; i < res.positions.size(); ++i) {
    const double z = std::abs(res.positions[i].z());
    if (z < 0.02) rim.push_back(res.spacing[i]);
    if (z > 0.19) pole.push_back(res.spacing[i]);
  }
  ASSERT_FALSE(rim.empty());
  ASSERT_FALSE(pole.empty());
  std::sort(rim.begin(), rim.end());
  std::sort(pole.begin(), pole.end());
  const double rim_d = rim[rim.size() / 2], pole_d = pole[pole.size() / 2];
  std::printf("ellipsoid: %zu samples in %d iterations (%s); median spacing rim %.4f (rho / 25 = %.4f), poles %.4f (rho x (0.04 + L) = %.4f)\n",
              res.positions.size(), res.iterations, pss::toString(res.stop), rim_d, 0.5 / 25, pole_d, 0.5 * 0.54);
  // The rim's k_max = 25 is a narrow peak that the shape-operator fit over a few site
  // spacings flattens somewhat: lfs 0.04 to 0.06 there.
  EXPECT_GT(rim_d, o.rho / 25.0);
  EXPECT_LT(rim_d, 1.5 * o.rho / 25.0);
  // The poles' lfs 1 / 0.2 = 5 is capped by the Lipschitz growth from the rim, about one
  // unit away along the surface: l <= 0.04 + 0.5 x 1 (and the spacing shows it).
  EXPECT_LT(pole_d, o.rho * (0.06 + o.lipschitz * 1.05));
  EXPECT_GT(pole_d, 0.6 * o.rho * (0.04 + o.lipschitz * 1.0));
  EXPECT_LT(rim_d, 0.2 * pole_d);
  // Lipschitz: |l_i - l_j| <= L |x_i - x_j| between nearest neighbours (l = d / rho).
  const std::vector<double> nn = nearestDistances(res.positions);
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& x : res.positions) xyz->push_back(pcl::PointXYZ(float(x.x()), float(x.y()), float(x.z())));
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(xyz);
  double worst = 0.0;
  pcl::Indices idx(2);
  std::vector<float> d2(2);
  for (std::size_t i = 0; i < res.positions.size(); ++i) {
    tree.nearestKSearch((*xyz)[i], 2, idx, d2);
    const double dl = std::abs(res.spacing[i] - res.spacing[idx[1]]) / o.rho;
    worst = std::max(worst, dl / ((res.positions[i] - res.positions[idx[1]]).norm() * o.lipschitz));
  }
  std::printf("ellipsoid: largest |dl| / (L |dx|) between neighbours %.3f\n", worst);
  // l(x) is the lower envelope of the cones of the sites near x (not of all sites), and the
  // sites' own limit runs along the surface: L-Lipschitz up to 15 %.
  EXPECT_LE(worst, 1.15);
  // The output defines a surface: support radii 2 x the spacing, exact normals.
  for (std::size_t i = 0; i < out.size(); ++i) {
    EXPECT_FLOAT_EQ(out[i].radius, float(o.support_scale * res.spacing[i]));
    const Eigen::Vector3d x = res.positions[i];
    const Eigen::Vector3d n = Eigen::Vector3d(x.x(), x.y(), x.z() / (c_axis * c_axis)).normalized();
    EXPECT_GT(std::abs(n.dot(res.normals[i])), 0.99);
  }
}

// Delta (the seed's: the original samples projected onto the surface of the new samples)
// falls as rho falls; the energy does not rise once the population is stable.
TEST(FloaterResampling, DeltaFallsWithRhoAndEnergyDoesNotRise) {
  const Cloud c = pss::test::torus(40000, 1.0, 0.35, 0.0, 9);
  auto run = [&](double rho, double& avg, double& mx) {
    pss::FloaterResampling<pcl::PointNormal> fr;
    fr.setInputCloud(c.makeShared());
    fr.setKSearch(16);
    pss::FloaterOptions o;
    o.rho = rho;
    o.initial_count = 300;
    fr.setOptions(o);
    pcl::PointCloud<pss::PointRadius>::Ptr out(new pcl::PointCloud<pss::PointRadius>);
    fr.process(*out);
    pss::PSSProjection<pss::PointRadius> proj;
    proj.setInputCloud(out);
    pss::PSSProjectionOptions po;
    po.bias_correction = false;
    po.projection.compute_curvature = false;
    proj.setOptions(po);
    pcl::PointCloud<pcl::PointXYZ>::Ptr q(new pcl::PointCloud<pcl::PointXYZ>);
    for (std::size_t i = 0; i < c.size(); i += 4) q->push_back(pcl::PointXYZ(c[i].x, c[i].y, c[i].z));
    proj.setQueryPoints(q);
    pcl::PointCloud<pcl::PointNormal> p;
    proj.process(p);
    avg = 0.0, mx = 0.0;
    std::size_t ok = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (std::isfinite(p[i].x)) {
        const double m = (p[i].getVector3fMap() - (*q)[i].getVector3fMap()).norm();
        avg += m, mx = std::max(mx, m), ++ok;
      }
    avg /= double(ok);
    const pss::FloaterResult& r = fr.getResult();
    int rises = 0, comparable = 0;
    for (std::size_t k = 1; k < r.energy.size(); ++k)
      if (r.population[k] == r.population[k - 1] && r.population[k - 1] == (k >= 2 ? r.population[k - 2] : 0)) {
        ++comparable;
        rises += r.energy[k] > r.energy[k - 1] * (1.0 + 1e-9);
      }
    std::printf("torus rho %.2f: %zu samples, delta avg %.3g max %.3g (%zu of %zu projected); energy rose in %d of %d stable steps\n",
                rho, out->size(), avg, mx, ok, p.size(), rises, comparable);
    EXPECT_GT(ok, p.size() * 99 / 100);
    EXPECT_EQ(rises, 0);
  };
  double a5 = 0, m5 = 0, a3 = 0, m3 = 0, a2 = 0, m2 = 0;
  run(0.5, a5, m5);
  run(0.3, a3, m3);
  run(0.2, a2, m2);
  EXPECT_LT(a3, a5);
  EXPECT_LT(a2, a3);
  EXPECT_LT(m2, m5);
}

// Local resampling: only the samples inside the region move, split or die; every sample
// outside is in the output bit for bit, first and in its order, and the spacing across the
// region's border is as regular as inside.
TEST(FloaterResampling, LocalResamplingLeavesTheRestUntouched) {
  const Cloud c = pss::test::fibonacciSphere(20000, 1.0);
  pss::FloaterResampling<pcl::PointNormal> fr;
  fr.setInputCloud(c.makeShared());
  fr.setKSearch(16);
  pss::FloaterOptions o;
  o.rho = 0.15;
  o.initial_count = 300;
  fr.setOptions(o);
  pcl::PointCloud<pss::PointRadius>::Ptr first(new pcl::PointCloud<pss::PointRadius>);
  fr.process(*first);
  // Resample the cap x > 0.5 at a finer rho: the field changes there only.
  const Eigen::AlignedBox3d region(Eigen::Vector3d(0.5, -2, -2), Eigen::Vector3d(2, 2, 2));
  pss::FloaterResampling<pcl::PointNormal> local;
  local.setInputCloud(c.makeShared());
  local.setKSearch(16);
  local.setOptions(o);
  local.setInitialSamples(first);
  local.setRegion(region);
  pcl::PointCloud<pss::PointRadius> second;
  local.process(second);
  std::size_t outside = 0;
  for (const auto& p : *first)
    if (!region.contains(p.getVector3fMap().cast<double>())) {
      ASSERT_LT(outside, second.size());
      EXPECT_EQ(std::memcmp(&p, &second[outside], sizeof(pss::PointRadius)), 0) << outside;
      ++outside;
    }
  std::size_t inside = 0;
  for (std::size_t i = outside; i < second.size(); ++i) inside += region.contains(second[i].getVector3fMap().cast<double>());
  std::printf("local resampling: %zu samples kept outside, %zu resampled (%zu inside the box)\n", outside,
              second.size() - outside, inside);
  EXPECT_GT(outside, first->size() / 2);
  EXPECT_GT(second.size() - outside, 10u);
  // Regular across the border: nearest-neighbour distance / spacing near x = 0.5.
  std::vector<Eigen::Vector3d> all;
  std::vector<double> spacing;
  for (const auto& p : second) all.push_back(p.getVector3fMap().cast<double>()), spacing.push_back(p.radius / o.support_scale);
  const std::vector<double> nn = nearestDistances(all);
  std::vector<double> border, interior;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const double rel = nn[i] / spacing[i];
    (std::abs(all[i].x() - 0.5) < 0.1 ? border : interior).push_back(rel);
  }
  double mb = 0, cb = 0, mi = 0, ci = 0;
  meanAndCv(border, mb, cb);
  meanAndCv(interior, mi, ci);
  std::printf("local resampling: nn / d across the border %.3f (cv %.3f), elsewhere %.3f (cv %.3f)\n", mb, cb, mi, ci);
  EXPECT_GT(mb, 0.75 * mi);
  EXPECT_LT(cb, 0.2);
}

TEST(FloaterResampling, SameOutputForAnyThreadCount) {
  const Cloud c = pss::test::torus(20000, 1.0, 0.35, 0.001, 11);
  const pss::PointSetSurface surface(pss::test::globalSamples(c, 0.08));
  pss::FloaterOptions o;
  o.rho = 0.4;
  o.initial_count = 200;
  o.threads = 1;
  const pss::FloaterResult a = pss::resampleFloaters(surface, o);
  o.threads = 2;
  const pss::FloaterResult b = pss::resampleFloaters(surface, o);
  o.threads = 3;
  const pss::FloaterResult d = pss::resampleFloaters(surface, o);
  ASSERT_EQ(a.positions.size(), b.positions.size());
  ASSERT_EQ(a.positions.size(), d.positions.size());
  for (std::size_t i = 0; i < a.positions.size(); ++i) {
    EXPECT_EQ(a.positions[i], b.positions[i]) << i;
    EXPECT_EQ(a.positions[i], d.positions[i]) << i;
  }
  EXPECT_EQ(a.population, b.population);
}

TEST(FloaterResampling, BadInputGetsAClearError) {
  const Cloud c = pss::test::fibonacciSphere(2000, 1.0);
  const pss::PointSetSurface surface(pss::test::globalSamples(c, 0.2));
  auto message = [&](const std::function<void()>& f) -> std::string {
    try {
      f();
    } catch (const pss::InvalidInputError& e) {
      return e.what();
    }
    return "";
  };
  pss::FloaterOptions o;
  o.rho = 0.0;
  EXPECT_NE(message([&] { pss::resampleFloaters(surface, o); }).find("rho = 0 must be positive"), std::string::npos);
  o.rho = -1.0;
  EXPECT_NE(message([&] { pss::resampleFloaters(surface, o); }).find("rho = -1"), std::string::npos);
  o = pss::FloaterOptions();
  o.lipschitz = 2.0;
  EXPECT_NE(message([&] { pss::resampleFloaters(surface, o); }).find("lipschitz = 2"), std::string::npos);
  o = pss::FloaterOptions();
  o.initial_count = 0;
  EXPECT_NE(message([&] { pss::resampleFloaters(surface, o); }).find("initial_count = 0"), std::string::npos);
  EXPECT_NE(message([&] { pss::resampleFloaters(surface, {}, nullptr, pss::FloaterOptions()); }).find("no initial floaters"),
            std::string::npos);
  // The adapter: an empty cloud, collinear points (a degenerate surface), a region without samples.
  pss::FloaterResampling<pcl::PointXYZ> fr;
  fr.setInputCloud(pcl::PointCloud<pcl::PointXYZ>().makeShared());
  pcl::PointCloud<pss::PointRadius> out;
  EXPECT_NE(message([&] { fr.process(out); }).find("empty"), std::string::npos);
  pcl::PointCloud<pcl::PointXYZ> line;
  for (int i = 0; i < 100; ++i) line.push_back(pcl::PointXYZ(float(i) * 0.01f, 0.0f, 0.0f));
  fr.setInputCloud(line.makeShared());
  EXPECT_NE(message([&] { fr.process(out); }).find("collinear"), std::string::npos);
  pcl::PointCloud<pcl::PointXYZ> sphere;
  for (const auto& p : c) sphere.push_back(pcl::PointXYZ(p.x, p.y, p.z));
  fr.setInputCloud(sphere.makeShared());
  fr.setRegion(Eigen::AlignedBox3d(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1)));
  EXPECT_NE(message([&] { fr.process(out); }).find("needs initial samples"), std::string::npos);
}

}  // namespace
