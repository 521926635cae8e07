// hoifit: a reproducible renderer workload, used by the backend parity tests and by
// `hoifit bench raster`: a closed ellipsoid of 2520 triangles in random poses in front of
// the camera, covering about 35% of a 256 x 256 mask, each compared with the hard
// silhouette of a nearby pose (so the energy and gradients are not trivial).
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "hoifit/raster.hpp"

namespace hoifit {

struct RasterTestbed {
  std::shared_ptr<RasterScene> scene;
  std::vector<RasterItem> items;
  std::vector<float> vertices;
};

// `masks` distinct target masks (made with the CPU backend's hard mode), `batch` items.
RasterTestbed make_raster_testbed(uint32_t batch, uint64_t seed, uint32_t width = 256,
                                  uint32_t height = 256, uint32_t masks = 8);

}  // namespace hoifit
