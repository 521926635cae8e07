#include "hoifit/primitives.hpp"

#include <cmath>
#include <map>
#include <numbers>

#include "hoifit/error.hpp"

namespace hoifit {

SimpleMesh make_uv_sphere(float radius, uint32_t segments, uint32_t rings) {
  if (segments < 3 || rings < 2) throw bad_input("uv sphere: need segments >= 3 and rings >= 2");
  SimpleMesh m;
  const double pi = std::numbers::pi;
  m.vertices.push_back({0.0f, radius, 0.0f});  // north pole
  for (uint32_t r = 1; r < rings; ++r) {
    const double phi = pi * r / rings;
    for (uint32_t s = 0; s < segments; ++s) {
      const double th = 2.0 * pi * s / segments;
      m.vertices.push_back({float(radius * std::sin(phi) * std::cos(th)),
                            float(radius * std::cos(phi)),
                            float(radius * std::sin(phi) * std::sin(th))});
    }
  }
  m.vertices.push_back({0.0f, -radius, 0.0f});  // south pole
  const uint32_t south = uint32_t(m.vertices.size() - 1);
  auto ring = [&](uint32_t r, uint32_t s) { return 1 + (r - 1) * segments + s % segments; };
  for (uint32_t s = 0; s < segments; ++s) m.triangles.push_back({0, ring(1, s + 1), ring(1, s)});
  for (uint32_t r = 1; r + 1 < rings; ++r)
    for (uint32_t s = 0; s < segments; ++s) {
      m.triangles.push_back({ring(r, s), ring(r, s + 1), ring(r + 1, s + 1)});
      m.triangles.push_back({ring(r, s), ring(r + 1, s + 1), ring(r + 1, s)});
    }
  for (uint32_t s = 0; s < segments; ++s)
    m.triangles.push_back({south, ring(rings - 1, s), ring(rings - 1, s + 1)});
  return m;
}

SimpleMesh make_box(float sx, float sy, float sz, uint32_t n) {
  if (n < 1) throw bad_input("box: need n >= 1");
  SimpleMesh m;
  std::map<std::array<int, 3>, uint32_t> index;  // lattice point -> vertex (welds edges)
  const int N = int(n);
  auto vertex = [&](int i, int j, int k) {
    auto [it, fresh] = index.try_emplace({i, j, k}, uint32_t(m.vertices.size()));
    if (fresh)
      m.vertices.push_back({sx * (float(i) / N - 0.5f), sy * (float(j) / N - 0.5f),
                            sz * (float(k) / N - 0.5f)});
    return it->second;
  };
  // Each face: a fixed axis at 0 or N, two running axes (u, v) ordered for outward winding.
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side)
      for (int u = 0; u < N; ++u)
        for (int v = 0; v < N; ++v) {
          auto at = [&](int a, int b) {
            std::array<int, 3> p{};
            p[axis] = side * N;
            p[(axis + 1) % 3] = side ? a : b;
            p[(axis + 2) % 3] = side ? b : a;
            return vertex(p[0], p[1], p[2]);
          };
          const uint32_t a = at(u, v), b = at(u + 1, v), c = at(u + 1, v + 1), d = at(u, v + 1);
          m.triangles.push_back({a, b, c});
          m.triangles.push_back({a, c, d});
        }
  return m;
}

}  // namespace hoifit
