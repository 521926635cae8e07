#include "synth/mesh_builder.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

namespace hoifit::synth {

uint32_t MeshBuilder::add(const Vec3& p) {
  positions_.push_back({float(p[0]), float(p[1]), float(p[2])});
  return uint32_t(positions_.size() - 1);
}

uint32_t MeshBuilder::cells(double length, uint32_t min_cells) const {
  return std::max(min_cells, uint32_t(std::ceil(length / cell_ - 1e-9)));
}

void MeshBuilder::triangle(uint32_t a, uint32_t b, uint32_t c, const Vec3& outward) {
  const auto& pa = positions_[a];
  const auto& pb = positions_[b];
  const auto& pc = positions_[c];
  const Vec3 e1{double(pb[0]) - pa[0], double(pb[1]) - pa[1], double(pb[2]) - pa[2]};
  const Vec3 e2{double(pc[0]) - pa[0], double(pc[1]) - pa[1], double(pc[2]) - pa[2]};
  const Vec3 n{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
               e1[0] * e2[1] - e1[1] * e2[0]};
  if (n[0] * outward[0] + n[1] * outward[1] + n[2] * outward[2] >= 0) {
    triangles_.push_back({a, b, c});
  } else {
    triangles_.push_back({a, c, b});
  }
}

void MeshBuilder::quad(uint32_t a, uint32_t b, uint32_t c, uint32_t d, const Vec3& outward) {
  triangle(a, b, c, outward);
  triangle(a, c, d, outward);
}

void MeshBuilder::box(const Vec3& lo, const Vec3& hi, const std::array<uint32_t, 3>& min_cells) {
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    const uint32_t nu = cells(hi[u] - lo[u], min_cells[u]);
    const uint32_t nv = cells(hi[v] - lo[v], min_cells[v]);
    for (int side = 0; side < 2; ++side) {
      Vec3 outward{};
      outward[axis] = side ? 1.0 : -1.0;
      // The (nu + 1) x (nv + 1) lattice of this face, row by row.
      const uint32_t first = uint32_t(positions_.size());
      for (uint32_t i = 0; i <= nu; ++i) {
        for (uint32_t j = 0; j <= nv; ++j) {
          Vec3 p{};
          p[axis] = side ? hi[axis] : lo[axis];
          p[u] = lo[u] + (hi[u] - lo[u]) * i / nu;
          p[v] = lo[v] + (hi[v] - lo[v]) * j / nv;
          add(p);
        }
      }
      const auto at = [&](uint32_t i, uint32_t j) { return first + i * (nv + 1) + j; };
      for (uint32_t i = 0; i < nu; ++i) {
        for (uint32_t j = 0; j < nv; ++j) {
          quad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1), outward);
        }
      }
    }
  }
}

void MeshBuilder::cylinder(const Vec3& centre, int axis, double radius, double length,
                           uint32_t segments) {
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  const uint32_t along = cells(length), rings = cells(radius);
  const auto point = [&](double along_axis, double r, uint32_t s) {
    const double phi = 2.0 * std::numbers::pi * (s % segments) / segments;
    Vec3 p = centre;
    p[axis] += along_axis;
    p[u] += r * std::cos(phi);
    p[v] += r * std::sin(phi);
    return p;
  };
  // The side: (along + 1) circles of `segments` vertices.
  const uint32_t side = uint32_t(positions_.size());
  for (uint32_t i = 0; i <= along; ++i) {
    for (uint32_t s = 0; s < segments; ++s) add(point(length * i / along, radius, s));
  }
  const auto at = [&](uint32_t i, uint32_t s) { return side + i * segments + s % segments; };
  for (uint32_t i = 0; i < along; ++i) {
    for (uint32_t s = 0; s < segments; ++s) {
      const double phi = 2.0 * std::numbers::pi * (s + 0.5) / segments;
      Vec3 outward{};
      outward[u] = std::cos(phi);
      outward[v] = std::sin(phi);
      quad(at(i, s), at(i, s + 1), at(i + 1, s + 1), at(i + 1, s), outward);
    }
  }
  // The caps: a centre vertex and `rings` concentric circles, the outermost being the
  // side's end circle.
  for (int end = 0; end < 2; ++end) {
    Vec3 outward{};
    outward[axis] = end ? 1.0 : -1.0;
    const double offset = end ? length : 0.0;
    Vec3 middle = centre;
    middle[axis] += offset;
    const uint32_t hub = add(middle);
    std::vector<uint32_t> inner(1, hub);  // the previous circle (the hub at first)
    for (uint32_t k = 1; k <= rings; ++k) {
      std::vector<uint32_t> circle(segments);
      for (uint32_t s = 0; s < segments; ++s) {
        circle[s] = k == rings ? at(end ? along : 0, s) : add(point(offset, radius * k / rings, s));
      }
      for (uint32_t s = 0; s < segments; ++s) {
        const uint32_t t = (s + 1) % segments;
        if (k == 1) {
          triangle(hub, circle[s], circle[t], outward);
        } else {
          quad(inner[s], circle[s], circle[t], inner[t], outward);
        }
      }
      inner = std::move(circle);
    }
  }
}

}  // namespace hoifit::synth
