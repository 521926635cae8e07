// The CPU backend of the renderer: the same stages as the Vulkan one (face setup, tile
// binning, per-tile forward + backward, per-face reduction, per-vertex gather), the same
// kernels/ math, multi-threaded and deterministic. Instantiated in float (the backend) and
// in double (the reference the gradient checks use).
#pragma once
#include <memory>
#include <vector>

#include "core/raster_common.hpp"
#include "cpu/thread_pool.hpp"
#include "hoifit/raster.hpp"

namespace hoifit::cpu {

template <class R>
struct SoftOutput {
  std::vector<R> energy;
  std::vector<R> grad;
  std::vector<float> silhouette;
  uint64_t pairs = 0;         // pixel-face pairs within the faces' boxes
  uint64_t pairs_within = 0;  // of those, within the blur radius
};

template <class R>
class SoftRasterCpu {
 public:
  explicit SoftRasterCpu(unsigned threads = 0);
  ~SoftRasterCpu();
  void set_scene(std::shared_ptr<const RasterScene> scene);
  // vertices: R triplets. No validation here (the Rasterizer front does it).
  SoftOutput<R> render(const std::vector<RasterItem>& items, const R* vertices,
                       size_t vertex_floats, const RasterOptions& options);
  // Hard mode (float only is meaningful; computed in R).
  HardResult render_hard(const std::vector<RasterItem>& items, const R* vertices);
  // Reference for tests: every pixel against every face, no binning.
  SoftOutput<R> render_brute_force(const std::vector<RasterItem>& items, const R* vertices,
                                   const RasterOptions& options);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

extern template class SoftRasterCpu<float>;
extern template class SoftRasterCpu<double>;

}  // namespace hoifit::cpu
