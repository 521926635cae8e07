// Checks and constants shared by both renderer backends.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>
#include <vector>

#include "core/raster_common.hpp"
#include "hoifit/error.hpp"

namespace hoifit {

RasterConstants raster_constants(uint32_t width, uint32_t height, float sigma) {
  RasterConstants c{};
  c.blur2 = static_cast<float>(static_cast<double>(sigma) * std::log(1.0 / 1e-4 - 1.0));
  double half = 0.5 * std::min(width, height);
  c.ndc_scale2 = static_cast<float>(1.0 / (half * half));
  // The boxes only cull (the exact d <= blur2 test decides); the margin covers float
  // rounding of pixel coordinates within 16384 pixels (ulp 0.002). A box side beyond
  // that lies off the image (masks are at most 16384 a side) and is clamped to it.
  c.blur_pixels = static_cast<float>(std::sqrt(static_cast<double>(c.blur2)) * half + 0.02);
  return c;
}

void validate_raster_scene(const RasterScene& scene) {
  // 1 x 1 up to 16384 x 16384; larger masks are refused, not truncated.
  constexpr uint32_t kMaxSide = 16384;
  if (scene.width == 0 || scene.height == 0 || scene.width > kMaxSide || scene.height > kMaxSide)
    throw bad_input("renderer: mask size " + std::to_string(scene.width) + "x" +
                    std::to_string(scene.height) + " out of range (1.." +
                    std::to_string(kMaxSide) + " per side)");
  const size_t pixels = size_t(scene.width) * scene.height;
  for (size_t m = 0; m < scene.masks.size(); ++m) {
    const auto& mask = scene.masks[m];
    if (mask.size() != pixels)
      throw bad_input("renderer: mask " + std::to_string(m) + " has " +
                      std::to_string(mask.size()) + " values, expected " +
                      std::to_string(pixels));
    for (float v : mask)
      if (!std::isfinite(v))
        throw bad_input("renderer: mask " + std::to_string(m) + " has a non-finite value");
  }
  for (size_t i = 0; i < scene.models.size(); ++i) {
    const auto& model = scene.models[i];
    for (const auto& tri : model.triangles)
      for (uint32_t v : tri)
        if (v >= model.vertex_count)
          throw bad_input("renderer: model " + std::to_string(i) + " has a face index " +
                          std::to_string(v) + " past its " +
                          std::to_string(model.vertex_count) + " vertices");
    // Posing data (optional): rest vertices and consecutive part ranges.
    const std::string name = "renderer: model " + std::to_string(i);
    if (model.rest.empty() && model.part_end.empty()) continue;
    if (model.rest.size() != model.vertex_count)
      throw bad_input(name + " has " + std::to_string(model.rest.size()) +
                      " rest vertices for " + std::to_string(model.vertex_count) + " vertices");
    for (const auto& v : model.rest)
      for (float c : v)
        if (!std::isfinite(c)) throw bad_input(name + " has a non-finite rest vertex");
    uint32_t previous = 0;
    for (uint32_t end : model.part_end) {
      if (end <= previous)
        throw bad_input(name + ": part ranges must ascend strictly (an empty part?)");
      previous = end;
    }
    if (previous != model.vertex_count)
      throw bad_input(name + ": its parts end at vertex " + std::to_string(previous) + ", not at " +
                      std::to_string(model.vertex_count));
  }
}

namespace {

// Items must not share vertices (maps, on the posed path): each item's vertex gradients
// (per-part sums) are written, not added, by the thread that renders it, so two items on
// one range would race and only one's would survive. `ranges` are (begin, end, item).
void require_disjoint(std::vector<std::tuple<size_t, size_t, size_t>> ranges, const char* what) {
  std::sort(ranges.begin(), ranges.end());
  for (size_t r = 1; r < ranges.size(); ++r) {
    const auto& [begin, end, item] = ranges[r];
    const auto& [previous_begin, previous_end, previous_item] = ranges[r - 1];
    if (begin < previous_end && begin < end && previous_begin < previous_end)
      throw bad_input("renderer: items " + std::to_string(std::min(item, previous_item)) +
                      " and " + std::to_string(std::max(item, previous_item)) + " share " +
                      what + " " + std::to_string(begin) + ".." +
                      std::to_string(std::min(end, previous_end)) +
                      " (each item needs its own: their gradients are written, not added)");
  }
}

}  // namespace

void validate_posed_call(const RasterScene& scene, const std::vector<PosedItem>& items,
                         const std::vector<AffineMap>& maps,
                         const std::array<double, 4>& sum_camera, const RasterOptions& options) {
  if (!(options.sigma > 0.0f) || !std::isfinite(options.sigma))
    throw bad_input("renderer: sigma must be positive and finite");
  for (double c : sum_camera)
    if (!std::isfinite(c)) throw bad_input("renderer: non-finite sum camera");
  for (size_t i = 0; i < items.size(); ++i) {
    const PosedItem& it = items[i];
    const std::string name = "renderer: item " + std::to_string(i);
    if (it.model >= scene.models.size())
      throw bad_input(name + ": model " + std::to_string(it.model) + " not in the scene");
    const RasterModel& model = scene.models[it.model];
    if (model.part_count() == 0)
      throw bad_input(name + ": model " + std::to_string(it.model) +
                      " has no rest vertices and parts to pose");
    if (options.loss != LossKind::None && it.mask >= scene.masks.size())
      throw bad_input(name + ": mask " + std::to_string(it.mask) + " not in the scene");
    if (size_t(it.map_offset) + model.part_count() > maps.size())
      throw bad_input(name + ": maps " + std::to_string(it.map_offset) + ".." +
                      std::to_string(size_t(it.map_offset) + model.part_count()) + " past the " +
                      std::to_string(maps.size()) + " given");
    for (float k : it.K)
      if (!std::isfinite(k)) throw bad_input(name + ": non-finite intrinsics");
    if (!(it.K[0] > 0.0f) || !(it.K[1] > 0.0f))
      throw bad_input(name + ": focal lengths must be positive");
    if (!std::isfinite(it.weight)) throw bad_input(name + ": non-finite weight");
  }
  std::vector<std::tuple<size_t, size_t, size_t>> ranges;
  ranges.reserve(items.size());
  for (size_t i = 0; i < items.size(); ++i)
    ranges.emplace_back(items[i].map_offset,
                        size_t(items[i].map_offset) + scene.models[items[i].model].part_count(), i);
  require_disjoint(std::move(ranges), "maps");
}

void validate_raster_call(const RasterScene& scene, const std::vector<RasterItem>& items,
                          const std::vector<float>& vertices, const RasterOptions& options) {
  if (!(options.sigma > 0.0f) || !std::isfinite(options.sigma))
    throw bad_input("renderer: sigma must be positive and finite");
  const LossKind loss = options.loss;
  if (vertices.size() % 3 != 0)
    throw bad_input("renderer: vertex array length " + std::to_string(vertices.size()) +
                    " is not a multiple of 3");
  const size_t vertex_count = vertices.size() / 3;
  for (size_t i = 0; i < items.size(); ++i) {
    const RasterItem& it = items[i];
    const std::string name = "renderer: item " + std::to_string(i);
    if (it.model >= scene.models.size())
      throw bad_input(name + ": model " + std::to_string(it.model) + " not in the scene");
    if (loss != LossKind::None && it.mask >= scene.masks.size())
      throw bad_input(name + ": mask " + std::to_string(it.mask) + " not in the scene");
    if (size_t(it.vertex_offset) + scene.models[it.model].vertex_count > vertex_count)
      throw bad_input(name + ": vertices " + std::to_string(it.vertex_offset) + ".." +
                      std::to_string(it.vertex_offset + scene.models[it.model].vertex_count) +
                      " past the " + std::to_string(vertex_count) + " given");
    for (float k : it.K)
      if (!std::isfinite(k)) throw bad_input(name + ": non-finite intrinsics");
    if (!(it.K[0] > 0.0f) || !(it.K[1] > 0.0f))
      throw bad_input(name + ": focal lengths must be positive");
    if (!std::isfinite(it.weight)) throw bad_input(name + ": non-finite weight");
  }
  // Without gradients (silhouettes, hard renders) items may share vertices.
  if (!options.gradients || loss == LossKind::None) return;
  std::vector<std::tuple<size_t, size_t, size_t>> ranges;
  ranges.reserve(items.size());
  for (size_t i = 0; i < items.size(); ++i)
    ranges.emplace_back(items[i].vertex_offset,
                        size_t(items[i].vertex_offset) + scene.models[items[i].model].vertex_count,
                        i);
  require_disjoint(std::move(ranges), "vertices");
}

ModelAdjacency build_adjacency(const RasterModel& model) {
  ModelAdjacency adj;
  adj.start.assign(model.vertex_count + 1, 0);
  for (const auto& tri : model.triangles)
    for (uint32_t v : tri) ++adj.start[v + 1];
  for (uint32_t v = 0; v < model.vertex_count; ++v) adj.start[v + 1] += adj.start[v];
  adj.corners.resize(model.triangles.size() * 3);
  std::vector<uint32_t> fill(adj.start.begin(), adj.start.end() - 1);
  for (uint32_t f = 0; f < model.triangles.size(); ++f)
    for (uint32_t c = 0; c < 3; ++c) adj.corners[fill[model.triangles[f][c]]++] = 3 * f + c;
  return adj;
}

std::vector<uint8_t> finite_items(const std::vector<RasterItem>& items,
                                  const std::vector<float>& vertices, const RasterScene& scene) {
  std::vector<uint8_t> ok(items.size(), 1);
  for (size_t i = 0; i < items.size(); ++i) {
    const float* v = vertices.data() + size_t(items[i].vertex_offset) * 3;
    const size_t n = size_t(scene.models[items[i].model].vertex_count) * 3;
    for (size_t k = 0; k < n; ++k)
      if (!std::isfinite(v[k])) {
        ok[i] = 0;
        break;
      }
  }
  return ok;
}

std::vector<uint8_t> finite_posed_items(const std::vector<PosedItem>& items,
                                        const std::vector<AffineMap>& maps,
                                        const RasterScene& scene, bool as_float) {
  std::vector<uint8_t> ok(items.size(), 1);
  for (size_t i = 0; i < items.size(); ++i) {
    const uint32_t parts = scene.models[items[i].model].part_count();
    for (uint32_t k = 0; k < parts && ok[i]; ++k)
      for (double c : maps[items[i].map_offset + k])
        if (!std::isfinite(c) || (as_float && !std::isfinite(static_cast<float>(c)))) {
          ok[i] = 0;
          break;
        }
  }
  return ok;
}

HardResult empty_hard_result(size_t items, size_t pixels) {
  HardResult out;
  out.coverage.assign(items * pixels, 0);
  out.face.assign(items * pixels, -1);
  out.depth.assign(items * pixels, std::numeric_limits<float>::infinity());
  return out;
}

}  // namespace hoifit
