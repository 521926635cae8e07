// The CPU Rasterizer: validation around SoftRasterCpu<float>.
#include <cmath>
#include <memory>

#include "core/raster_common.hpp"
#include "cpu/raster_cpu.hpp"
#include "hoifit/error.hpp"

namespace hoifit {
namespace {

class CpuRasterizer final : public Rasterizer {
 public:
  explicit CpuRasterizer(unsigned threads) : core_(threads) {}
  std::string name() const override { return "cpu"; }

  void set_scene(std::shared_ptr<const RasterScene> scene) override {
    if (!scene) throw internal_error("renderer: null scene");
    validate_raster_scene(*scene);
    scene_ = scene;
    core_.set_scene(std::move(scene));
  }

  RasterResult render(const std::vector<RasterItem>& items, const std::vector<float>& vertices,
                      const RasterOptions& options) override {
    check(items, vertices, options);
    cpu::SoftOutput<float> r = core_.render(items, vertices.data(), vertices.size(), options);
    RasterResult out;
    out.energy = std::move(r.energy);
    out.grad = std::move(r.grad);
    out.silhouette = std::move(r.silhouette);
    out.pairs = r.pairs;
    out.pairs_within = r.pairs_within;
    return out;
  }

  HardResult render_hard(const std::vector<RasterItem>& items,
                         const std::vector<float>& vertices) override {
    RasterOptions hard;
    hard.loss = LossKind::None;
    check(items, vertices, hard);
    return core_.render_hard(items, vertices.data());
  }

 private:
  void check(const std::vector<RasterItem>& items, const std::vector<float>& vertices,
             const RasterOptions& options) const {
    if (!scene_) throw internal_error("renderer: render() before set_scene()");
    validate_raster_call(*scene_, items, vertices, options);
  }

  cpu::SoftRasterCpu<float> core_;
  std::shared_ptr<const RasterScene> scene_;
};

}  // namespace

std::unique_ptr<Rasterizer> make_cpu_rasterizer(unsigned threads) {
  return std::make_unique<CpuRasterizer>(threads);
}

}  // namespace hoifit
