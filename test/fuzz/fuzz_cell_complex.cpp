// libFuzzer target: decodes a small point-sampled cell complex from arbitrary bytes,
// validates it, and when valid builds it, projects query points on and near it and meshes it.
//
// Layout: byte 0 = flags (bit 0: smooth blend 9.6, bit 1: no constraints, bit 2: covariance
// at the query, bit 3: samples carry a normal and a tangent), byte 1 = cells (1 + byte % 8),
// byte 2 = queries (1 + byte % 8); then per cell: byte dim (% 3), byte closed (bit 0), float
// h, byte boundary count (% 4) and one byte per reference (byte - 4: dangling and negative
// ids occur), byte sample count (% 7), then per sample float x y z [nx ny nz tx ty tz]; then
// per query: byte cell, byte sample, float dx dy dz (an offset in units of the cell's h,
// clamped to [-2, 2]). Missing bytes read as zero.
//
// With flag bit 4, a closed polyline follows: byte cell (the cell to trim, any dimension),
// byte points (3 + byte % 6), per point byte sample and float dx dy dz (an offset in units of
// the cell's h, clamped to [-2, 2]); the cell is trimmed (trimPatch, keep = byte % 3, curve
// spacing h / 4) and the result's curve samples are projected onto it.
//
// pss::InvalidInputError is the expected outcome of a complex that does not validate. A
// crash, a sanitizer report, another exception, a hang, a projection with status Ok and a
// non-finite point, or a mesh (meshCellComplex) with a vertex index out of range is a bug.
#include <pss/cellcomplex/cell_complex.h>
#include <pss/cellcomplex/complex_ray.h>
#include <pss/cellcomplex/complex_mesh.h>
#include <pss/cellcomplex/trim.h>
#include <pss/common/exceptions.h>

#include <pcl/console/print.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace {

class Reader {
public:
  Reader(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  unsigned byte() { return i_ < n_ ? d_[i_++] : 0u; }
  float real() {
    std::uint8_t b[4] = {0, 0, 0, 0};
    for (auto& x : b) x = std::uint8_t(byte());
    float v;
    std::memcpy(&v, b, sizeof v);
    return v;
  }
  Eigen::Vector3d vec() {
    const float x = real(), y = real(), z = real();
    return Eigen::Vector3d(x, y, z);
  }

private:
  const std::uint8_t* d_;
  std::size_t n_, i_ = 0;
};

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 3) return 0;
  Reader in(data, size);
  const unsigned flags = in.byte();
  const int n_cells = 1 + int(in.byte() % 8);
  const int n_queries = 1 + int(in.byte() % 8);
  pss::CellComplex cc;
  for (int c = 0; c < n_cells; ++c) {
    pss::Cell cell;
    cell.dim = int(in.byte() % 3);
    cell.closed = (in.byte() & 1u) != 0;
    cell.h = in.real();
    const int nb = int(in.byte() % 4);
    for (int k = 0; k < nb; ++k) cell.boundary.push_back(int(in.byte()) - 4);
    const int ns = int(in.byte() % 7);
    for (int s = 0; s < ns; ++s) {
      pss::CellSample sample(in.vec());
      if (flags & 8u) {
        sample.normal = in.vec();
        sample.tangent = in.vec();
      }
      cell.samples.push_back(sample);
    }
    cc.addCell(std::move(cell));
  }
  pss::CellComplexOptions o;
  o.boundary_mode = (flags & 1u) ? pss::BoundaryMode::SmoothBlend : pss::BoundaryMode::HalfSpace;
  o.use_constraints = (flags & 2u) == 0;
  o.covariance_at_centroid = (flags & 4u) == 0;
  o.threads = 1;
  try {
    cc.setOptions(o);
    cc.build();  // validates
  } catch (const pss::InvalidInputError&) {
    return 0;
  }
  for (int q = 0; q < n_queries; ++q) {
    const pss::Cell& cell = cc.cell(int(in.byte()) % cc.size());
    const pss::CellSample& s = cell.samples[in.byte() % cell.samples.size()];
    Eigen::Vector3d off = in.vec();
    for (int k = 0; k < 3; ++k) off(k) = std::isfinite(off(k)) ? std::clamp(off(k), -2.0, 2.0) : 0.0;
    const Eigen::Vector3d x = s.position + cell.h * off;
    for (const pss::CellProjection& r : {cc.project(s.position), cc.project(x), cc.projectOntoCell(0, x)})
      if (r.status == pss::PointStatus::Ok && !r.point.allFinite()) std::abort();  // the property under test
    // A ray from x through the sample: a hit is finite, with a unit normal facing the origin
    // when it has one, on the ray's front side up to the hit tolerance, which is relative to
    // the landed cell's h (ComplexRayOptions::tolerance); cells of fuzzed complexes differ in
    // h by dozens of orders of magnitude.
    pss::ComplexRayOptions ro;
    ro.max_steps = 100;
    const pss::ComplexRayCaster caster(cc, ro);
    const pss::ComplexRayHit h = caster.intersect(x, s.position - x + Eigen::Vector3d(1e-3, 0, 0) * cell.h);
    if (h.hit() && (!h.point.allFinite() || !std::isfinite(h.t) || h.cell < 0 || h.cell >= cc.size())) std::abort();
    if (h.hit() && h.t < -1e-6 * std::max(cell.h, cc.cell(h.cell).h)) std::abort();
    if (h.hit() && h.normal.allFinite() && std::abs(h.normal.norm() - 1.0) > 1e-6) std::abort();
  }
  // The mesh of the complex: indices in range.
  const pss::ComplexMesh m = pss::meshCellComplex(cc);
  for (Eigen::Index t = 0; t < m.triangles.cols(); ++t)
    for (int k = 0; k < 3; ++k)
      if (m.triangles(k, t) < 0 || m.triangles(k, t) >= m.vertices.cols()) std::abort();
  if (flags & 16u) {
    // Trimming: a closed polyline near a cell's samples. A refusal is InvalidInputError; a
    // result is a built complex with one more curve whose samples project onto it finitely.
    const int target = int(in.byte()) % cc.size();
    const pss::Cell& cell = cc.cell(target);
    const int np = 3 + int(in.byte() % 6);
    Eigen::Matrix3Xd curve(3, np);
    for (int k = 0; k < np; ++k) {
      const pss::CellSample& s = cell.samples[in.byte() % cell.samples.size()];
      Eigen::Vector3d off = in.vec();
      for (int a = 0; a < 3; ++a) off(a) = std::isfinite(off(a)) ? std::clamp(off(a), -2.0, 2.0) : 0.0;
      curve.col(k) = s.position + cell.h * off;
    }
    pss::TrimOptions to;
    to.keep = pss::TrimKeep(in.byte() % 3);
    to.spacing = cell.h / 4.0;
    double length = 0.0;  // a curve of many samples is valid but slow: keep inputs fast
    for (int k = 0; k < np; ++k) length += (curve.col((k + 1) % np) - curve.col(k)).norm();
    if (!(length <= 400.0 * to.spacing)) return 0;
    pss::TrimInfo info;
    pss::CellComplex trimmed;
    try {
      trimmed = pss::trimPatch(cc, target, curve, to, &info);
    } catch (const pss::InvalidInputError&) {
      return 0;
    }
    if (!trimmed.built() || info.curve < 0 || info.curve >= trimmed.size() || trimmed.cell(info.curve).dim != 1) std::abort();
    for (const pss::CellSample& s : trimmed.cell(info.curve).samples) {
      const pss::CellProjection r = trimmed.project(s.position);
      if (r.status == pss::PointStatus::Ok && !r.point.allFinite()) std::abort();
    }
  }
  return 0;
}
