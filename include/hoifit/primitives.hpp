// hoifit: simple closed meshes for tests, benchmarks and examples.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

namespace hoifit {

struct SimpleMesh {
  std::vector<std::array<float, 3>> vertices;
  std::vector<std::array<uint32_t, 3>> triangles;
};

// A closed UV sphere of the given radius centred at the origin: `segments` around, `rings`
// from pole to pole; 2 * segments * (rings - 1) triangles (36 x 36 -> 2520).
SimpleMesh make_uv_sphere(float radius, uint32_t segments, uint32_t rings);

// A closed axis-aligned box centred at the origin, each face split into n x n quads
// (12 n^2 triangles), vertices welded along the edges.
SimpleMesh make_box(float sx, float sy, float sz, uint32_t n);

}  // namespace hoifit
