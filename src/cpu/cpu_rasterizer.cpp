// The CPU Rasterizer: validation around SoftRasterCpu<float>, and the posed path: the
// items' vertices posed from their maps by kernels/pose_math.glsl in float from the maps
// rounded to float, as the Vulkan backend poses them (the same bits: both backends render
// the same vertices), rendered by the same core, and reduced per part by the same kernel
// in double, from the vertices posed in double (compensated sequential sums per part, as
// precise as the host's were: the energy's finite-difference checks resolve them).
#include <cmath>
#include <limits>
#include <memory>
#include <type_traits>

#include "core/raster_common.hpp"
#include "cpu/pose_kernels.hpp"
#include "cpu/raster_cpu.hpp"
#include "cpu/thread_pool.hpp"
#include "hoifit/error.hpp"

namespace hoifit {
namespace {

class CpuRasterizer final : public Rasterizer {
 public:
  explicit CpuRasterizer(unsigned threads) : core_(threads), pool_(threads) {}
  std::string name() const override { return "cpu"; }
  unsigned host_threads() const override { return pool_.size(); }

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

  PosedResult render_posed(const std::vector<PosedItem>& items, const std::vector<AffineMap>& maps,
                           const std::array<double, 4>& sum_camera,
                           const RasterOptions& options) override {
    if (!scene_) throw internal_error("renderer: render_posed() before set_scene()");
    validate_posed_call(*scene_, items, maps, sum_camera, options);
    PosedResult out;
    out.energy.reserve(items.size());
    out.parts.assign(maps.size(), PartSums{});
    const glm::dvec4 camera(sum_camera[0], sum_camera[1], sum_camera[2], sum_camera[3]);
    const bool gradients = options.gradients && options.loss != LossKind::None;
    const std::vector<uint8_t> finite = finite_posed_items(items, maps, *scene_, true);
    // The items a chunk at a time (at most kChunkVertices posed vertices, 24 bytes each with
    // their gradients), so that memory does not grow with the batch (all combinations x all
    // frames in one call); items are independent, so the bits do not depend on the chunks.
    for (size_t begin = 0; begin < items.size();) {
      size_t end = begin;
      size_t chunk_vertices = 0;
      while (end < items.size()) {
        const size_t n = scene_->models[items[end].model].vertex_count;
        if (end > begin && (chunk_vertices + n > kChunkVertices ||
                            (options.max_items_per_submission != 0 &&
                             end - begin >= options.max_items_per_submission)))
          break;
        chunk_vertices += n;
        ++end;
      }
      render_posed_chunk(items, begin, end, chunk_vertices, maps, camera, gradients, finite,
                         options, out);
      begin = end;
    }
    return out;
  }

 private:
  static constexpr size_t kChunkVertices = size_t(1) << 21;

  // render_posed of items [begin, end), `vertex_count` vertices in all: appends their
  // energies (and silhouettes) to `out` and writes their part sums.
  void render_posed_chunk(const std::vector<PosedItem>& items, size_t begin, size_t end,
                          size_t vertex_count, const std::vector<AffineMap>& maps,
                          const glm::dvec4& camera, bool gradients,
                          const std::vector<uint8_t>& finite, const RasterOptions& options,
                          PosedResult& out) {
    // Items as the core renders them: vertices at consecutive offsets.
    std::vector<RasterItem> raster_items(end - begin);
    uint32_t offset = 0;
    for (size_t i = begin; i < end; ++i) {
      const PosedItem& it = items[i];
      raster_items[i - begin] = RasterItem{it.model, it.mask, offset, it.weight, it.K};
      offset += scene_->models[it.model].vertex_count;
    }
    std::vector<float> vertices(vertex_count * 3);
    pool_.parallel_for(end - begin, [&](size_t j) {
      float* posed_out = vertices.data() + 3 * size_t(raster_items[j].vertex_offset);
      for_each_vertex<float>(items[begin + j], maps,
                             [&](uint32_t, uint32_t v, const glm::vec3& posed, const glm::vec3&) {
                               for (int c = 0; c < 3; ++c) posed_out[3 * v + c] = posed[c];
                             });
    });
    cpu::SoftOutput<float> r =
        core_.render(raster_items, vertices.data(), vertices.size(), options);
    const size_t first = out.energy.size();
    out.energy.insert(out.energy.end(), r.energy.begin(), r.energy.end());
    out.silhouette.insert(out.silhouette.end(), r.silhouette.begin(), r.silhouette.end());
    out.pairs += r.pairs;
    out.pairs_within += r.pairs_within;
    ++out.submissions;
    pool_.parallel_for(end - begin, [&](size_t j) {
      const size_t i = begin + j;
      const PosedItem& it = items[i];
      const RasterModel& model = scene_->models[it.model];
      std::vector<kernels::d::PartSums> sums(model.part_count(), kernels::d::part_sums_zero());
      std::vector<kernels::d::PartSums> compensation = sums;
      for_each_vertex<double>(it, maps, [&](uint32_t part, uint32_t v, const glm::dvec3& posed,
                                            const glm::dvec3& rest) {
        glm::dvec3 g(0.0);
        if (gradients) {
          const float* gv = r.grad.data() + 3 * (size_t(raster_items[j].vertex_offset) + v);
          g = glm::dvec3(gv[0], gv[1], gv[2]);
        }
        kernels::d::part_sums_add_vertex(sums[part], compensation[part], rest, posed, g, camera);
      });
      for (uint32_t k = 0; k < model.part_count(); ++k)
        out.parts[it.map_offset + k] =
            to_part_sums(kernels::d::part_sums_finish(sums[k], compensation[k]));
      if (!finite[i]) {
        out.energy[first + j] = std::numeric_limits<float>::quiet_NaN();
        for (uint32_t k = 0; k < model.part_count(); ++k) {
          PartSums& p = out.parts[it.map_offset + k];
          for (AffineMap* m : {&p.grad, &p.du, &p.dv})
            m->fill(std::numeric_limits<double>::quiet_NaN());
          p.uv.fill(std::numeric_limits<double>::quiet_NaN());
        }
      }
    });
  }

  void check(const std::vector<RasterItem>& items, const std::vector<float>& vertices,
             const RasterOptions& options) const {
    if (!scene_) throw internal_error("renderer: render() before set_scene()");
    validate_raster_call(*scene_, items, vertices, options);
  }

  // Calls fn(part, v, posed, rest) for every vertex of the item's model in order, posed from
  // the item's maps: in float (kernels::f::pose_point, the maps rounded to float) for the
  // renderer's vertices, as the Vulkan path's pose_vertices computes them; in double
  // (kernels::d::pose_point) for the reductions' vertices.
  template <class Real, class Fn>
  void for_each_vertex(const PosedItem& item, const std::vector<AffineMap>& maps, Fn&& fn) const {
    static_assert(std::is_same_v<Real, float> || std::is_same_v<Real, double>);
    using Vec4 = glm::vec<4, Real>;
    using Vec3 = glm::vec<3, Real>;
    const RasterModel& model = scene_->models[item.model];
    uint32_t v = 0;
    for (uint32_t k = 0; k < model.part_count(); ++k) {
      const AffineMap& m = maps[item.map_offset + k];
      auto row = [&](int r) {
        return Vec4(Real(m[4 * r]), Real(m[4 * r + 1]), Real(m[4 * r + 2]), Real(m[4 * r + 3]));
      };
      const Vec4 row0 = row(0), row1 = row(1), row2 = row(2);
      for (; v < model.part_end[k]; ++v) {
        const Vec3 rest(model.rest[v][0], model.rest[v][1], model.rest[v][2]);
        if constexpr (std::is_same_v<Real, float>) {
          fn(k, v, kernels::f::pose_point(row0, row1, row2, rest), rest);
        } else {
          fn(k, v, kernels::d::pose_point(row0, row1, row2, rest), rest);
        }
      }
    }
  }

  static PartSums to_part_sums(const kernels::d::PartSums& s) {
    PartSums out;
    const glm::dvec4 rows[9] = {s.g0, s.g1, s.g2, s.u0, s.u1, s.u2, s.v0, s.v1, s.v2};
    AffineMap* targets[3] = {&out.grad, &out.du, &out.dv};
    for (int k = 0; k < 9; ++k)
      for (int c = 0; c < 4; ++c) (*targets[k / 3])[4 * (k % 3) + c] = rows[k][c];
    out.uv = {s.uv.x, s.uv.y};
    return out;
  }

  cpu::SoftRasterCpu<float> core_;
  ThreadPool pool_;
  std::shared_ptr<const RasterScene> scene_;
};

}  // namespace

std::unique_ptr<Rasterizer> make_cpu_rasterizer(unsigned threads) {
  return std::make_unique<CpuRasterizer>(threads);
}

}  // namespace hoifit
