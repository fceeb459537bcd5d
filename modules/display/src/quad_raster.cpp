// Software rasterisation of valid quads into a test map (seed ch. 10; math.md "Adaptive
// sampling for display"): what the GPU path draws, with its backface culling.
#include <pss/display/quad_raster.h>

#include <algorithm>
#include <cmath>

namespace pss {

bool projectPoint(const PinholeCamera& camera, const Eigen::Vector3d& p, Eigen::Vector2d& pixel, double& depth) {
  const Eigen::Vector3d v = p - camera.eye;
  depth = v.dot(camera.forward);
  if (!(depth > 0)) return false;
  const double x = v.dot(camera.right) / depth, y = v.dot(camera.up) / depth;
  if (camera.fx > 0) {
    pixel = Eigen::Vector2d(camera.cx + camera.fx * x, camera.cy - camera.fy * y);
  } else {
    // The inverse of PinholeCamera::ray: x = (2 (i + 0.5) / w - 1) tan aspect, y = (1 - 2 (j + 0.5) / h) tan.
    const double aspect = double(camera.width) / double(camera.height);
    pixel = Eigen::Vector2d((x / (camera.tan_half_fov * aspect) + 1.0) * 0.5 * camera.width - 0.5,
                            (1.0 - y / camera.tan_half_fov) * 0.5 * camera.height - 0.5);
  }
  return std::isfinite(pixel.x()) && std::isfinite(pixel.y());
}

bool facesAway(const DisplayQuad& quad, const Eigen::Vector3d& eye) {
  for (int k = 0; k < 4; ++k)
    if (!(quad.normal[k].dot(eye - quad.corner[k]) > 0)) return true;
  return false;
}

namespace {

struct Vertex {
  Eigen::Vector2d p;
  double inv_z;          // 1 / depth, interpolated linearly in the image
  Eigen::Vector3d n_z;   // normal / depth
};

double edge(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

std::size_t rasterizeTriangle(const Vertex& a, const Vertex& b, const Vertex& c, std::int32_t id, TestMap& map) {
  const double area = edge(a.p, b.p, c.p);
  // Front faces keep the positive winding of the making view (its footprint is x0 -> x1, y0 -> y1
  // with y down); a zero area draws nothing.
  if (!(area > 0)) return 0;
  // Pixel centres on an edge belong to both triangles (a tolerance of 1e-9 of the area): the
  // corners of first-view quads sit exactly on pixel centres, and the depth test decides.
  const double tol = -1e-9 * area;
  const int xa = std::max(0, static_cast<int>(std::ceil(std::min({a.p.x(), b.p.x(), c.p.x()}) - 1e-6)));
  const int xb = std::min(map.width - 1, static_cast<int>(std::floor(std::max({a.p.x(), b.p.x(), c.p.x()}) + 1e-6)));
  const int ya = std::max(0, static_cast<int>(std::ceil(std::min({a.p.y(), b.p.y(), c.p.y()}) - 1e-6)));
  const int yb = std::min(map.height - 1, static_cast<int>(std::floor(std::max({a.p.y(), b.p.y(), c.p.y()}) + 1e-6)));
  std::size_t written = 0;
  for (int y = ya; y <= yb; ++y)
    for (int x = xa; x <= xb; ++x) {
      const Eigen::Vector2d q(x, y);
      const double wa = edge(b.p, c.p, q), wb = edge(c.p, a.p, q), wc = edge(a.p, b.p, q);
      if (wa < tol || wb < tol || wc < tol) continue;
      const double inv_z = (wa * a.inv_z + wb * b.inv_z + wc * c.inv_z) / area;
      if (!(inv_z > 0)) continue;
      const double z = 1.0 / inv_z;
      const std::size_t k = static_cast<std::size_t>(y) * map.width + x;
      if (!(z < map.depth[k])) continue;  // ties keep the earlier quad
      const Eigen::Vector3d n = (wa * a.n_z + wb * b.n_z + wc * c.n_z) / area;
      const double len = n.norm();
      if (!(len > 0)) continue;
      map.depth[k] = static_cast<float>(z);
      map.normal[k] = (n / len).cast<float>();
      map.quad[k] = id;
      ++written;
    }
  return written;
}

}  // namespace

std::size_t rasterizeQuad(const DisplayQuad& quad, const PinholeCamera& camera, std::int32_t id, TestMap& map) {
  Vertex v[4];
  for (int k = 0; k < 4; ++k) {
    double z = 0;
    if (!projectPoint(camera, quad.corner[k], v[k].p, z)) return 0;
    v[k].inv_z = 1.0 / z;
    v[k].n_z = quad.normal[k] / z;
  }
  return rasterizeTriangle(v[0], v[1], v[2], id, map) + rasterizeTriangle(v[0], v[2], v[3], id, map);
}

}  // namespace pss
