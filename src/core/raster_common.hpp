// Internal helpers shared by the renderer backends.
#pragma once
#include <cstdint>
#include <vector>

#include "hoifit/raster.hpp"

namespace hoifit {

// Vertex -> face corners (3 * face + corner), CSR, corners in face order: the gather that
// turns per-face gradients into per-vertex ones without atomics, in a fixed order.
struct ModelAdjacency {
  std::vector<uint32_t> start;    // vertex_count + 1
  std::vector<uint32_t> corners;  // 3 * face_count
};
ModelAdjacency build_adjacency(const RasterModel& model);

// 1 per item whose vertices are all finite. Items with a non-finite vertex get a NaN
// energy and NaN gradients (the optimiser stops that combination; the others go on).
std::vector<uint8_t> finite_items(const std::vector<RasterItem>& items,
                                  const std::vector<float>& vertices, const RasterScene& scene);

// 1 per posed item whose maps are all finite (in float too, when as_float: what the Vulkan
// backend uploads).
std::vector<uint8_t> finite_posed_items(const std::vector<PosedItem>& items,
                                        const std::vector<AffineMap>& maps,
                                        const RasterScene& scene, bool as_float);

// A HardResult for `pixels` pixels of each of `items` items, with nothing covered.
HardResult empty_hard_result(size_t items, size_t pixels);

}  // namespace hoifit
