// The Vulkan backend of the soft silhouette renderer. One submission evaluates a sub-batch
// of items through eight dispatches (shaders/*.comp; math in kernels/):
//   face_setup   (face, item)       FaceData per face
//   bin_count    (item; 32 lanes)   per face segment: faces per tile
//   bin_scan     (item)             tile counts and offsets, segment cursors; need -> host
//   bin_fill     (item; 32 lanes)   ascending face ids per tile
// (Binning is serial per segment of faces: deterministic order without atomics or sorting.
// It also keeps every invocation's loop iterations far below lavapipe's cap of 65535 loop
// iterations per invocation, past which llvmpipe silently leaves loops.)
//   raster_soft  (tx, ty, item)     forward, loss, backward into one slot per bin entry
//   face_reduce  (face, item)       per-face gradient: its slots in tile order
//   vertex_grad  (vertex, item)     per-vertex gradient through the projection
//   item_energy  (item)             energy: tiles summed in a fixed order
// Scratch buffers are per-item regions of fixed stride (max faces, max vertices, bin
// capacity); sub-batches are sized so that every binding fits maxStorageBufferRange and a
// memory budget. A sub-batch whose bins overflow is redone with larger bins (counted in
// RasterResult::bin_regrows). Per call the host uploads item descriptors and vertices and
// reads back energies and vertex gradients (and silhouettes only when asked).
//
// The posed path (render_posed) adds two dispatches around the same eight:
//   pose_vertices (vertex, item)    V = A_k v + b_k from the item's part maps, into a device
//                                   buffer that face_setup and vertex_grad read
//   pose_reduce   (part, item)      after vertex_grad (whose output stays on the device):
//                                   the part's sums G, JU, JV, SU, SV (kernels/pose_math.glsl)
// The rest vertices, per-vertex part ids and part ranges are scene data (uploaded once); per
// call the host uploads item descriptors and 12 floats per part per item, and reads back
// energies and 40 floats per part per item. Every dispatch is followed by a memory barrier
// (Recorder::dispatch), which orders pose_vertices -> face_setup and vertex_grad ->
// pose_reduce.
#include "vulkan/raster_vk.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>

#include "core/raster_common.hpp"
#include "cpu/kernels.hpp"
#include "cpu/pose_kernels.hpp"
#include "hoifit/error.hpp"
#include "vulkan/context.hpp"

namespace hoifit {
namespace {

namespace abi = kernels::abi;

// The shader's description of one item (RasterItem or PosedItem), its vertices at `offset`.
template <class Item>
abi::ItemDesc item_desc(const Item& it, uint32_t offset) {
  abi::ItemDesc d{};
  d.model = it.model;
  d.mask = it.mask;
  d.vertex_offset = offset;
  d.weight = it.weight;
  d.K = glm::vec4(it.K[0], it.K[1], it.K[2], it.K[3]);
  return d;
}

using vk::Buffer;
using vk::Memory;

constexpr uint64_t kScratchBudget = 768ull << 20;  // all per-item scratch of a submission
// llvmpipe leaves a loop after 65535 iterations per invocation (in all of its loops
// together): a raster_soft lane iterates up to ~19 times per face of its tile (face loop and
// row loop, forward and backward), so lavapipe gets at most this many faces per tile.
constexpr uint32_t kMaxFacesPerTileLlvmpipe = 3400;

uint32_t ceil_div(uint64_t a, uint64_t b) { return uint32_t((a + b - 1) / b); }

class VulkanRasterizer final : public Rasterizer {
 public:
  explicit VulkanRasterizer(std::shared_ptr<vk::Context> context) : ctx_(std::move(context)) {
    const vk::DeviceInfo& info = ctx_->info();
    // raster_soft adds within subgroups and keeps up to 8 subgroups' partial sums.
    if (!info.subgroup_compute_arithmetic || info.subgroup_size < 4)
      throw Error(ErrorKind::NoDevice,
                  "renderer: " + info.name +
                      " lacks subgroup arithmetic in compute shaders (subgroup size " +
                      std::to_string(info.subgroup_size) + "); use --backend cpu");
    llvmpipe_ = info.driver.find("llvmpipe") != std::string::npos;
    rec_ = std::make_unique<vk::Recorder>(ctx_);
    const char* profile = std::getenv("HOIFIT_PROFILE");
    profile_ = profile && std::string(profile) == "1";
  }

  std::string name() const override { return "vulkan (" + ctx_->info().name + ")"; }

  void set_scene(std::shared_ptr<const RasterScene> scene) override {
    if (!scene) throw internal_error("renderer: null scene");
    validate_raster_scene(*scene);
    scene_ = scene;
    std::vector<abi::ModelDesc> models;
    std::vector<uint32_t> faces;
    std::vector<uint32_t> adjacency;
    face_stride_ = 1;
    vertex_stride_ = 1;
    for (const RasterModel& m : scene->models) {
      abi::ModelDesc d{};
      d.face_offset = uint32_t(faces.size() / 3);
      d.face_count = uint32_t(m.triangles.size());
      d.vertex_count = m.vertex_count;
      for (const auto& t : m.triangles) faces.insert(faces.end(), t.begin(), t.end());
      // Adjacency region: vertex_count + 1 absolute starts, then the corners.
      ModelAdjacency adj = build_adjacency(m);
      d.adj_offset = uint32_t(adjacency.size());
      const uint32_t corners_at = d.adj_offset + m.vertex_count + 1;
      for (uint32_t s : adj.start) adjacency.push_back(corners_at + s);
      adjacency.insert(adjacency.end(), adj.corners.begin(), adj.corners.end());
      models.push_back(d);
      face_stride_ = std::max(face_stride_, d.face_count);
      vertex_stride_ = std::max(vertex_stride_, d.vertex_count);
    }
    std::vector<float> masks;
    for (const auto& m : scene->masks) masks.insert(masks.end(), m.begin(), m.end());
    const uint64_t range = ctx_->info().max_storage_buffer_range;
    if (masks.size() * 4 > range)
      throw bad_input("renderer: the masks take " + std::to_string(masks.size() * 4 >> 20) +
                      " MiB, more than this device binds at once (" +
                      std::to_string(range >> 20) + " MiB); use a smaller mask size");
    // Posing data: rest vertices (3 floats each), per-vertex part ids and part ranges.
    std::vector<abi::PoseModelDesc> pose_models;
    std::vector<float> rest;
    std::vector<uint32_t> vertex_part, part_ranges;
    part_stride_ = 1;
    for (const RasterModel& m : scene->models) {
      abi::PoseModelDesc d{};
      d.rest_offset = uint32_t(vertex_part.size());
      d.part_offset = uint32_t(part_ranges.size() / 2);
      d.part_count = m.part_count();
      d.vertex_count = m.vertex_count;
      uint32_t begin = 0;
      for (uint32_t k = 0; k < m.part_count(); ++k) {
        part_ranges.insert(part_ranges.end(), {begin, m.part_end[k]});
        for (uint32_t v = begin; v < m.part_end[k]; ++v) {
          vertex_part.push_back(k);
          rest.insert(rest.end(), m.rest[v].begin(), m.rest[v].end());
        }
        begin = m.part_end[k];
      }
      pose_models.push_back(d);
      part_stride_ = std::max(part_stride_, d.part_count);
    }
    pose_models_ = upload(pose_models.data(), pose_models.size() * sizeof(abi::PoseModelDesc));
    rest_ = upload(rest.data(), rest.size() * 4);
    vertex_part_ = upload(vertex_part.data(), vertex_part.size() * 4);
    part_ranges_ = upload(part_ranges.data(), part_ranges.size() * 4);
    models_ = upload(models.data(), models.size() * sizeof(abi::ModelDesc));
    faces_ = upload(faces.data(), faces.size() * 4);
    adjacency_ = upload(adjacency.data(), adjacency.size() * 4);
    masks_ = upload(masks.data(), masks.size() * 4);
    // A first guess of the bin need (faces x tiles each face touches); grown when exceeded.
    bin_capacity_ = std::max(bin_capacity_, face_stride_ * 4 + 1024);
  }

  // Fault injection for tests of the callers' recovery: HOIFIT_FAULT=device_lost@N or oom@N
  // makes the N-th render call (1-based, counted per process) fail as a lost device or an
  // exhausted device memory would.
  static void inject_fault() {
    static std::atomic<uint64_t> calls{0};
    const char* spec = std::getenv("HOIFIT_FAULT");
    const uint64_t call = ++calls;
    if (spec == nullptr || *spec == '\0') return;
    const std::string text(spec);
    const std::size_t at = text.find('@');
    const std::string kind = text.substr(0, at);
    const uint64_t n =
        at == std::string::npos ? 1 : std::strtoull(text.c_str() + at + 1, nullptr, 10);
    if (call != n) return;
    if (kind == "device_lost") {
      throw Error(ErrorKind::DeviceLost,
                  "vulkan: device lost (injected by HOIFIT_FAULT=" + text + ")");
    }
    if (kind == "oom") {
      throw Error(ErrorKind::OutOfMemory,
                  "vulkan: out of device memory (injected by HOIFIT_FAULT=" + text + ")");
    }
  }

  RasterResult render(const std::vector<RasterItem>& items, const std::vector<float>& vertices,
                      const RasterOptions& options) override {
    inject_fault();
    check(items, vertices, options);
    RasterResult out;
    out.energy.assign(items.size(), 0.0f);
    if (options.gradients) out.grad.assign(vertices.size(), 0.0f);
    const size_t pixels = size_t(scene_->width) * scene_->height;
    if (options.silhouette) out.silhouette.assign(items.size() * pixels, 0.0f);
    const std::vector<uint8_t> finite = finite_items(items, vertices, *scene_);
    const uint32_t batch =
        sub_batch_size(options.silhouette, false, options.max_items_per_submission);
    for (size_t first = 0; first < items.size(); first += batch) {
      const uint32_t n = uint32_t(std::min<size_t>(batch, items.size() - first));
      run_soft(items, vertices, options, first, n, out);
    }
    for (size_t i = 0; i < items.size(); ++i) {
      if (finite[i]) continue;
      out.energy[i] = std::numeric_limits<float>::quiet_NaN();
      if (options.gradients) {
        const size_t at = size_t(items[i].vertex_offset) * 3;
        const size_t nv = size_t(scene_->models[items[i].model].vertex_count) * 3;
        std::fill(out.grad.begin() + at, out.grad.begin() + at + nv,
                  std::numeric_limits<float>::quiet_NaN());
      }
    }
    return out;
  }

  HardResult render_hard(const std::vector<RasterItem>& items,
                         const std::vector<float>& vertices) override {
    RasterOptions hard;
    hard.loss = LossKind::None;
    check(items, vertices, hard);
    const size_t pixels = size_t(scene_->width) * scene_->height;
    HardResult out = empty_hard_result(items.size(), pixels);
    const uint32_t batch = sub_batch_size(false, true);
    for (size_t first = 0; first < items.size(); first += batch) {
      const uint32_t n = uint32_t(std::min<size_t>(batch, items.size() - first));
      run_hard(items, vertices, first, n, out);
    }
    return out;
  }

  PosedResult render_posed(const std::vector<PosedItem>& items, const std::vector<AffineMap>& maps,
                           const std::array<double, 4>& sum_camera,
                           const RasterOptions& options) override {
    inject_fault();
    if (!scene_) throw internal_error("renderer: render_posed() before set_scene()");
    validate_posed_call(*scene_, items, maps, sum_camera, options);
    PosedResult out;
    out.energy.assign(items.size(), 0.0f);
    out.parts.assign(maps.size(), PartSums{});
    const size_t pixels = size_t(scene_->width) * scene_->height;
    if (options.silhouette) out.silhouette.assign(items.size() * pixels, 0.0f);
    const std::vector<uint8_t> finite = finite_posed_items(items, maps, *scene_, true);
    const uint32_t batch =
        sub_batch_size(options.silhouette, false, options.max_items_per_submission);
    for (size_t first = 0; first < items.size(); first += batch) {
      const uint32_t n = uint32_t(std::min<size_t>(batch, items.size() - first));
      run_posed(items, maps, sum_camera, options, first, n, out);
    }
    for (size_t i = 0; i < items.size(); ++i) {
      if (finite[i]) continue;
      out.energy[i] = std::numeric_limits<float>::quiet_NaN();
      const uint32_t parts = scene_->models[items[i].model].part_count();
      for (uint32_t k = 0; k < parts; ++k) {
        PartSums& p = out.parts[items[i].map_offset + k];
        for (AffineMap* m : {&p.grad, &p.du, &p.dv})
          m->fill(std::numeric_limits<double>::quiet_NaN());
        p.uv.fill(std::numeric_limits<double>::quiet_NaN());
      }
    }
    return out;
  }

 private:
  // --- buffers -------------------------------------------------------------------------
  // The buffer is at least 16 bytes (zero-padded); only `bytes` are read from `data`.
  Buffer upload(const void* data, uint64_t bytes) {
    const uint64_t size = std::max<uint64_t>(bytes, 16);
    Buffer staging = ctx_->create_buffer(size, Memory::Upload);
    std::memset(staging.mapped(), 0, size);
    if (data && bytes > 0) std::memcpy(staging.mapped(), data, bytes);
    Buffer device = ctx_->create_buffer(size, Memory::Device);
    rec_->begin();
    rec_->copy(staging, 0, device, 0, size);
    rec_->submit_and_wait();
    return device;
  }

  // Grow-only: reallocates when the buffer is smaller than asked.
  void ensure(Buffer& b, uint64_t bytes, Memory memory) {
    bytes = std::max<uint64_t>(bytes, 16);
    if (b.size() < bytes) {
      b = Buffer();
      b = ctx_->create_buffer(bytes, memory);
    }
  }

  // --- sizing --------------------------------------------------------------------------
  uint32_t tiles() const { return tiles_x() * tiles_y(); }
  uint32_t tiles_x() const { return ceil_div(scene_->width, abi::TILE); }
  uint32_t tiles_y() const { return ceil_div(scene_->height, abi::TILE); }

  // Largest binding per item, in bytes, for the current bin capacity.
  struct PerItem {
    uint64_t largest = 0;
    uint64_t total = 0;
  };
  PerItem per_item_bytes(bool silhouette, bool hard) const {
    const uint64_t pixels = uint64_t(scene_->width) * scene_->height;
    const uint64_t sizes[] = {
        uint64_t(face_stride_) * sizeof(abi::FaceData),  // faces
        uint64_t(tiles()) * 8,                            // tile info
        uint64_t(tiles()) * abi::BIN_SEGMENTS * 4,        // segment counts
        uint64_t(tiles()) * 8,                            // tile results
        uint64_t(bin_capacity_) * 4,                      // bins
        hard ? 0 : uint64_t(bin_capacity_) * 24,          // slot gradients
        hard ? 0 : uint64_t(face_stride_) * 24,           // face gradients
        uint64_t(vertex_stride_) * 12 * 2,                // vertices in, gradients out
        uint64_t(part_stride_) * 4 * (12 + abi::POSE_SUMS_FLOATS),  // posed path: maps, sums
        silhouette ? pixels * 4 : 0,                      // silhouettes
        hard ? pixels * 8 : 0,                            // hard results
    };
    PerItem p;
    for (uint64_t s : sizes) p.largest = std::max(p.largest, s), p.total += s;
    return p;
  }

  uint32_t sub_batch_size(bool silhouette, bool hard, uint32_t cap = 0) const {
    const vk::DeviceInfo& info = ctx_->info();
    const PerItem p = per_item_bytes(silhouette, hard);
    uint64_t n = info.max_storage_buffer_range / p.largest;
    if (info.max_memory_allocation_size)
      n = std::min(n, info.max_memory_allocation_size / p.largest);
    n = std::min<uint64_t>(n, std::max<uint64_t>(1, kScratchBudget / p.total));
    n = std::min<uint64_t>(n, info.max_workgroup_count[2]);
    n = std::min<uint64_t>(n, info.max_workgroup_count[1]);
    if (cap) n = std::min<uint64_t>(n, cap);
    if (n == 0)
      throw Error(ErrorKind::OutOfMemory,
                  "renderer: one item needs " + std::to_string(p.largest >> 20) +
                      " MiB in one binding, more than " + info.name + " allows (" +
                      std::to_string(info.max_storage_buffer_range >> 20) +
                      " MiB); use a smaller mask or mesh");
    return uint32_t(n);
  }

  // --- one sub-batch -------------------------------------------------------------------
  abi::RasterParams params(const RasterOptions& o, uint32_t n) const {
    const RasterConstants c = raster_constants(scene_->width, scene_->height, o.sigma);
    abi::RasterParams p{};
    p.width = scene_->width;
    p.height = scene_->height;
    p.tiles_x = tiles_x();
    p.tiles_y = tiles_y();
    p.item_count = n;
    p.face_stride = face_stride_;
    p.bin_capacity = bin_capacity_;
    p.sigma = o.sigma;
    p.inv_sigma = 1.0f / o.sigma;
    p.blur2 = c.blur2;
    p.ndc_scale2 = c.ndc_scale2;
    p.blur_pixels = c.blur_pixels;
    p.loss = o.loss == LossKind::Mask ? abi::LOSS_MASK
             : o.loss == LossKind::Mse ? abi::LOSS_MSE
                                       : abi::LOSS_NONE;
    p.flags = (o.silhouette ? abi::FLAG_WRITE_SILHOUETTE : 0u) |
              (o.gradients ? abi::FLAG_GRADIENTS : 0u);
    return p;
  }

  // Packs the sub-batch's items and vertices (each item its own copy, so items may share
  // vertices in the caller's array) into the upload buffers.
  void pack(const std::vector<RasterItem>& items, const std::vector<float>& vertices,
            size_t first, uint32_t n) {
    ensure(items_, uint64_t(n) * sizeof(abi::ItemDesc), Memory::Upload);
    ensure(vertices_, uint64_t(n) * vertex_stride_ * 12, Memory::Upload);
    auto* desc = items_.data<abi::ItemDesc>();
    float* packed = vertices_.data<float>();
    for (uint32_t i = 0; i < n; ++i) {
      const RasterItem& it = items[first + i];
      const uint32_t nv = scene_->models[it.model].vertex_count;
      const abi::ItemDesc d = item_desc(it, i * vertex_stride_);
      desc[i] = d;
      std::memcpy(packed + size_t(d.vertex_offset) * 3,
                  vertices.data() + size_t(it.vertex_offset) * 3, size_t(nv) * 12);
    }
  }

  // posed: the posed path, whose vertices and gradients stay on the device (posed_,
  // posed_grad_) instead of vertices_ and grad_out_.
  void ensure_scratch(uint32_t n, bool silhouette, bool hard, bool posed = false) {
    const uint64_t pixels = uint64_t(scene_->width) * scene_->height;
    ensure(face_data_, uint64_t(n) * face_stride_ * sizeof(abi::FaceData), Memory::Device);
    ensure(tile_info_, uint64_t(n) * tiles() * 8, Memory::Device);
    ensure(tile_result_, uint64_t(n) * tiles() * 8, Memory::Device);
    ensure(bins_, uint64_t(n) * bin_capacity_ * 4, Memory::Device);
    ensure(seg_counts_, uint64_t(n) * tiles() * abi::BIN_SEGMENTS * 4, Memory::Device);
    ensure(bin_status_, uint64_t(n) * 8, Memory::Readback);
    if (!hard) {
      ensure(slot_grad_, uint64_t(n) * bin_capacity_ * 24, Memory::Device);
      ensure(face_grad_, uint64_t(n) * face_stride_ * 24, Memory::Device);
      if (!posed) ensure(grad_out_, uint64_t(n) * vertex_stride_ * 12, Memory::Readback);
      ensure(energy_, uint64_t(n) * 4, Memory::Readback);
      ensure(silhouette_, silhouette ? uint64_t(n) * pixels * 4 : 16, Memory::Readback);
    } else {
      ensure(hard_out_, uint64_t(n) * pixels * 8, Memory::Readback);
    }
  }

  using Ranges = std::vector<vk::BufferRange>;
  static vk::BufferRange whole(const Buffer& b) { return {&b, 0, 0}; }

  // The binning stages, shared by soft and hard mode. Returns false when some item's bins
  // overflowed (after growing the capacity for the redo).
  void record_binning(const abi::RasterParams& p, uint32_t n, const Buffer& vertices) {
    const uint32_t push = sizeof(abi::RasterParams);
    rec_->dispatch(ctx_->pipeline("face_setup", 5, push),
                   Ranges{whole(items_), whole(models_), whole(faces_), whole(vertices),
                          whole(face_data_)},
                   &p, push, ceil_div(face_stride_, 64), n);
    rec_->timestamp("face_setup");
    rec_->dispatch(ctx_->pipeline("bin_count", 4, push),
                   Ranges{whole(items_), whole(models_), whole(face_data_), whole(seg_counts_)},
                   &p, push, n);
    rec_->dispatch(ctx_->pipeline("bin_scan", 3, push),
                   Ranges{whole(seg_counts_), whole(tile_info_), whole(bin_status_)}, &p, push, n);
    rec_->dispatch(ctx_->pipeline("bin_fill", 6, push),
                   Ranges{whole(items_), whole(models_), whole(face_data_), whole(seg_counts_),
                          whole(bin_status_), whole(bins_)},
                   &p, push, n);
    rec_->timestamp("binning");
  }

  // HOIFIT_PROFILE=1: per-stage GPU times of each submission on stderr.
  void print_timings(uint32_t n) const {
    const auto t = rec_->timings();
    std::fprintf(stderr, "[hoifit profile] %u items:", n);
    for (size_t i = 1; i < t.size(); ++i)
      std::fprintf(stderr, " %s %.3f ms", t[i].first.c_str(), t[i].second - t[i - 1].second);
    std::fprintf(stderr, "\n");
  }

  // After a submission: true when every item's bins fit; else grows the capacity.
  bool bins_fit(uint32_t n, RasterResult* stats) {
    uint32_t need = 0, largest_tile = 0;
    const uint32_t* status = bin_status_.data<uint32_t>();
    for (uint32_t i = 0; i < n; ++i) {
      need = std::max(need, status[2 * i]);
      largest_tile = std::max(largest_tile, status[2 * i + 1]);
    }
    // A lane of raster_soft loops over its tile's faces: keep it clear of llvmpipe's
    // per-invocation loop cap (see above) rather than return wrong results.
    if (llvmpipe_ && largest_tile > kMaxFacesPerTileLlvmpipe)
      throw Error(ErrorKind::BadInput,
                  "renderer: " + std::to_string(largest_tile) +
                      " faces fall on one 16x16 tile, more than lavapipe handles (" +
                      std::to_string(kMaxFacesPerTileLlvmpipe) +
                      "); use a larger mask, a simpler mesh, a GPU or --backend cpu");
    if (need <= bin_capacity_) return true;
    bin_capacity_ = need + need / 4 + 256;
    if (stats) ++stats->bin_regrows;
    return false;
  }

  // The soft stages after the upload: binning, forward (+ backward) and energies, reading the
  // items' vertices from `vertices` and writing their gradients to `grad`.
  void record_soft(const abi::RasterParams& p, uint32_t n, bool backward, const Buffer& vertices,
                   const Buffer& grad) {
    const uint32_t push = sizeof(abi::RasterParams);
    record_binning(p, n, vertices);
    rec_->dispatch(ctx_->pipeline("raster_soft", 8, push),
                   Ranges{whole(items_), whole(masks_), whole(face_data_), whole(tile_info_),
                          whole(bins_), whole(slot_grad_), whole(tile_result_),
                          whole(silhouette_)},
                   &p, push, tiles_x(), tiles_y(), n);
    rec_->timestamp("raster_soft");
    if (backward) {
      rec_->dispatch(ctx_->pipeline("face_reduce", 8, push),
                     Ranges{whole(items_), whole(models_), whole(face_data_), whole(tile_info_),
                            whole(bins_), whole(slot_grad_), whole(tile_result_),
                            whole(face_grad_)},
                     &p, push, ceil_div(face_stride_, 64), n);
      rec_->dispatch(ctx_->pipeline("vertex_grad", 6, push),
                     Ranges{whole(items_), whole(models_), whole(adjacency_), whole(vertices),
                            whole(face_grad_), whole(grad)},
                     &p, push, ceil_div(vertex_stride_, 64), n);
      rec_->timestamp("face_reduce+vertex_grad");
    }
    rec_->dispatch(ctx_->pipeline("item_energy", 3, push),
                   Ranges{whole(items_), whole(tile_result_), whole(energy_)}, &p, push, n);
    rec_->timestamp("item_energy");
  }

  void run_soft(const std::vector<RasterItem>& items, const std::vector<float>& vertices,
                const RasterOptions& o, size_t first, uint32_t n, RasterResult& out) {
    const bool backward = o.gradients && o.loss != LossKind::None;
    for (;;) {
      // The capacity may have grown: re-derive the sub-batch size and split further.
      const uint32_t fit = sub_batch_size(o.silhouette, false, o.max_items_per_submission);
      if (fit < n) {
        for (uint32_t s = 0; s < n; s += fit)
          run_soft(items, vertices, o, first + s, std::min(fit, n - s), out);
        return;
      }
      pack(items, vertices, first, n);
      ensure_scratch(n, o.silhouette, false);
      const abi::RasterParams p = params(o, n);
      rec_->begin();
      rec_->timestamp("start");
      record_soft(p, n, backward, vertices_, grad_out_);
      rec_->submit_and_wait();
      ++out.submissions;
      if (profile_) print_timings(n);
      if (bins_fit(n, &out)) break;
    }
    const float* energy = energy_.data<float>();
    const float* grad = grad_out_.data<float>();
    const size_t pixels = size_t(scene_->width) * scene_->height;
    for (uint32_t i = 0; i < n; ++i) {
      const RasterItem& it = items[first + i];
      out.energy[first + i] = energy[i];
      if (o.gradients && backward) {
        const size_t nv = size_t(scene_->models[it.model].vertex_count) * 3;
        float* dst = out.grad.data() + size_t(it.vertex_offset) * 3;
        const float* src = grad + size_t(i) * vertex_stride_ * 3;
        for (size_t k = 0; k < nv; ++k) dst[k] += src[k];
      }
      if (o.silhouette)
        std::memcpy(out.silhouette.data() + (first + i) * pixels,
                    silhouette_.data<float>() + size_t(i) * pixels, pixels * 4);
    }
  }

  // The posed path's sub-batch: item descriptors and float maps at a stride of part_stride_
  // per item (unused slots zero).
  void pack_posed(const std::vector<PosedItem>& items, const std::vector<AffineMap>& maps,
                  size_t first, uint32_t n) {
    ensure(items_, uint64_t(n) * sizeof(abi::ItemDesc), Memory::Upload);
    ensure(maps_, uint64_t(n) * part_stride_ * 48, Memory::Upload);
    auto* desc = items_.data<abi::ItemDesc>();
    float* packed = maps_.data<float>();
    std::memset(packed, 0, size_t(n) * part_stride_ * 48);
    for (uint32_t i = 0; i < n; ++i) {
      const PosedItem& it = items[first + i];
      const abi::ItemDesc d = item_desc(it, i * vertex_stride_);
      desc[i] = d;
      const uint32_t parts = scene_->models[it.model].part_count();
      for (uint32_t k = 0; k < parts; ++k) {
        const AffineMap& m = maps[it.map_offset + k];
        float* dst = packed + 12 * (size_t(i) * part_stride_ + k);
        for (int c = 0; c < 12; ++c) dst[c] = static_cast<float>(m[c]);
      }
    }
  }

  void run_posed(const std::vector<PosedItem>& items, const std::vector<AffineMap>& maps,
                 const std::array<double, 4>& sum_camera, const RasterOptions& o, size_t first,
                 uint32_t n, PosedResult& out) {
    const bool backward = o.gradients && o.loss != LossKind::None;
    for (;;) {
      // As run_soft: the capacity may have grown, split further.
      const uint32_t fit = sub_batch_size(o.silhouette, false, o.max_items_per_submission);
      if (fit < n) {
        for (uint32_t s = 0; s < n; s += fit)
          run_posed(items, maps, sum_camera, o, first + s, std::min(fit, n - s), out);
        return;
      }
      pack_posed(items, maps, first, n);
      ensure_scratch(n, o.silhouette, false, true);
      ensure(posed_, uint64_t(n) * vertex_stride_ * 12, Memory::Device);
      ensure(posed_grad_, uint64_t(n) * vertex_stride_ * 12, Memory::Device);
      ensure(part_sums_, uint64_t(n) * part_stride_ * abi::POSE_SUMS_FLOATS * 4, Memory::Readback);
      const abi::RasterParams p = params(o, n);
      abi::PoseParams pp{};
      pp.item_count = n;
      pp.vertex_stride = vertex_stride_;
      pp.part_stride = part_stride_;
      pp.flags = backward ? abi::POSE_FLAG_GRADIENTS : 0u;
      pp.camera = glm::vec4(float(sum_camera[0]), float(sum_camera[1]), float(sum_camera[2]),
                            float(sum_camera[3]));
      const uint32_t pose_push = sizeof(abi::PoseParams);
      rec_->begin();
      rec_->timestamp("start");
      rec_->dispatch(ctx_->pipeline("pose_vertices", 6, pose_push),
                     Ranges{whole(items_), whole(pose_models_), whole(rest_), whole(vertex_part_),
                            whole(maps_), whole(posed_)},
                     &pp, pose_push, ceil_div(vertex_stride_, 64), n);
      rec_->timestamp("pose_vertices");
      record_soft(p, n, backward, posed_, posed_grad_);
      rec_->dispatch(ctx_->pipeline("pose_reduce", 7, pose_push),
                     Ranges{whole(items_), whole(pose_models_), whole(part_ranges_), whole(rest_),
                            whole(posed_), whole(posed_grad_), whole(part_sums_)},
                     &pp, pose_push, part_stride_, n);
      rec_->timestamp("pose_reduce");
      rec_->submit_and_wait();
      ++out.submissions;
      if (profile_) print_timings(n);
      RasterResult stats;
      const bool fits = bins_fit(n, &stats);
      out.bin_regrows += stats.bin_regrows;
      if (fits) break;
    }
    const float* energy = energy_.data<float>();
    const float* sums = part_sums_.data<float>();
    const size_t pixels = size_t(scene_->width) * scene_->height;
    for (uint32_t i = 0; i < n; ++i) {
      const PosedItem& it = items[first + i];
      out.energy[first + i] = energy[i];
      const uint32_t parts = scene_->models[it.model].part_count();
      for (uint32_t k = 0; k < parts; ++k) {
        const float* src = sums + abi::POSE_SUMS_FLOATS * (size_t(i) * part_stride_ + k);
        PartSums& dst = out.parts[it.map_offset + k];
        for (int c = 0; c < 12; ++c) {
          dst.grad[c] = src[c];
          dst.du[c] = src[12 + c];
          dst.dv[c] = src[24 + c];
        }
        dst.uv = {src[36], src[37]};
      }
      if (o.silhouette)
        std::memcpy(out.silhouette.data() + (first + i) * pixels,
                    silhouette_.data<float>() + size_t(i) * pixels, pixels * 4);
    }
  }

  void run_hard(const std::vector<RasterItem>& items, const std::vector<float>& vertices,
                size_t first, uint32_t n, HardResult& out) {
    RasterOptions o;
    o.loss = LossKind::None;
    o.gradients = false;
    for (;;) {
      const uint32_t fit = sub_batch_size(false, true);
      if (fit < n) {
        for (uint32_t s = 0; s < n; s += fit)
          run_hard(items, vertices, first + s, std::min(fit, n - s), out);
        return;
      }
      pack(items, vertices, first, n);
      ensure_scratch(n, false, true);
      const abi::RasterParams p = params(o, n);
      const uint32_t push = sizeof(abi::RasterParams);
      rec_->begin();
      record_binning(p, n, vertices_);
      rec_->dispatch(ctx_->pipeline("raster_hard", 8, push),
                     Ranges{whole(items_), whole(models_), whole(faces_), whole(vertices_),
                            whole(face_data_), whole(tile_info_), whole(bins_), whole(hard_out_)},
                     &p, push, tiles_x(), tiles_y(), n);
      rec_->submit_and_wait();
      if (bins_fit(n, nullptr)) break;
    }
    const size_t pixels = size_t(scene_->width) * scene_->height;
    const uint32_t* hard = hard_out_.data<uint32_t>();
    for (size_t k = 0; k < size_t(n) * pixels; ++k) {
      const size_t at = first * pixels + k;
      const uint32_t face_plus_one = hard[2 * k];
      if (face_plus_one == 0) continue;
      out.coverage[at] = 1;
      out.face[at] = int32_t(face_plus_one - 1);
      std::memcpy(&out.depth[at], &hard[2 * k + 1], 4);
    }
  }

  void check(const std::vector<RasterItem>& items, const std::vector<float>& vertices,
             const RasterOptions& options) const {
    if (!scene_) throw internal_error("renderer: render() before set_scene()");
    validate_raster_call(*scene_, items, vertices, options);
  }

  std::shared_ptr<vk::Context> ctx_;
  std::shared_ptr<const RasterScene> scene_;
  uint32_t face_stride_ = 1;
  uint32_t vertex_stride_ = 1;
  uint32_t part_stride_ = 1;  // most parts of a model (posed path)
  uint32_t bin_capacity_ = 4096;
  bool profile_ = false;
  bool llvmpipe_ = false;  // Mesa's CPU driver, with its loop cap
  // Scene data (device memory).
  Buffer models_, faces_, adjacency_, masks_;
  Buffer pose_models_, rest_, vertex_part_, part_ranges_;  // posed path
  // Per call.
  Buffer items_, vertices_;
  // Scratch and results.
  Buffer face_data_, tile_info_, tile_result_, bins_, slot_grad_, face_grad_;
  Buffer seg_counts_, bin_status_, grad_out_, energy_, silhouette_, hard_out_;
  // Posed path: maps (upload), posed vertices and their gradients (device), sums (readback).
  Buffer maps_, posed_, posed_grad_, part_sums_;
  // Declared after the buffers, so destroyed before them: its destructor waits for work
  // still pending (after a fence timeout) before the buffers that work uses are freed.
  std::unique_ptr<vk::Recorder> rec_;
};

}  // namespace

std::unique_ptr<Rasterizer> make_vulkan_rasterizer(std::shared_ptr<vk::Context> context) {
  return std::make_unique<VulkanRasterizer>(std::move(context));
}

std::unique_ptr<Rasterizer> make_vulkan_rasterizer(int device) {
  vk::ContextOptions options;
  options.device = device;
  return make_vulkan_rasterizer(vk::Context::create(options));
}

}  // namespace hoifit
