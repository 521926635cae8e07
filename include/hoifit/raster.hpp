// hoifit: the batched differentiable soft-silhouette renderer.
//
// One call evaluates a batch of items. An item is a posed triangle mesh (vertices in the
// OpenCV camera frame, in cm: x right, y down, z forward), the intrinsics of the mask it is
// compared with, the mask and a weight. Models (topologies) and masks live in a Scene that
// is set once and shared by many items (all combinations x all frames of a video).
//
// Conventions (those of PyTorch3D's SoftSilhouetteShader as the D3D-HOI reference uses it):
//   - projection u = fx x / z + cx, v = fy y / z + cy, in mask pixels; row 0 at the top;
//     pixel (i, j) (column i, row j) has its centre at (i + 0.5, j + 0.5);
//   - distances are squared 2D distances in PyTorch3D's NDC units: pixels / (min(W, H) / 2);
//     d_j is the signed squared distance from the pixel centre to face j, negative strictly
//     inside the face (either winding: no back-face culling);
//   - D_j = sigmoid(-d_j / sigma); faces with d_j > blur2 = sigma * ln(1/1e-4 - 1) are
//     ignored; S = 1 - prod_j (1 - D_j) over ALL faces within the blur radius (no top-K
//     truncation: the product does not depend on order; it is taken in face order);
//   - faces with a vertex at z <= 1e-8, with twice-area <= 1e-8 (NDC^2) or with a projected
//     coordinate beyond 1e6 pixels are skipped;
//   - mask energy (LossKind::Mask): E = weight * mean_pixels(0.3 P (S-M)^2 + 0.6 M (S-M)^2 +
//     0.1 (S-M)^2), P = [S > 0] without gradient; LossKind::Mse: E = weight * mean (S-M)^2;
//   - dE/dV flows through the perspective projection, z included.
// Hard mode (no gradient): binary coverage at pixel centres (inside or on an edge), and the
// nearest face id and its perspective-correct depth per pixel.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace hoifit {

// A triangle mesh topology shared by items.
struct RasterModel {
  uint32_t vertex_count = 0;
  std::vector<std::array<uint32_t, 3>> triangles;
  // Optional, for Rasterizer::render_posed (empty: the model is rendered from given
  // vertices only): the canonical vertices (e.g. CAD frame), vertex_count of them, and the
  // model's parts as consecutive vertex ranges: part k holds the vertices
  // [part_end[k - 1], part_end[k]) (part_end[-1] = 0); part_end ascends strictly and ends at
  // vertex_count. Every vertex of part k is posed by that part's affine map.
  std::vector<std::array<float, 3>> rest;
  std::vector<uint32_t> part_end;
  uint32_t part_count() const { return uint32_t(part_end.size()); }
};

// Everything that stays fixed while an optimiser iterates: image size, models, masks.
struct RasterScene {
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<RasterModel> models;
  // Each mask is height x width values in [0, 1], row-major, row 0 at the top.
  std::vector<std::vector<float>> masks;
};

struct RasterItem {
  uint32_t model = 0;          // index into scene.models
  uint32_t mask = 0;           // index into scene.masks (unused with LossKind::None)
  uint32_t vertex_offset = 0;  // first vertex of this item in the batch's vertex array
  float weight = 1.0f;         // the item's energy is weight * the per-pixel mean
  std::array<float, 4> K{};    // fx, fy, cx, cy in mask pixels
};

enum class LossKind { Mask, Mse, None };

// The posed path (Rasterizer::render_posed): an item's mesh is its model's rest vertices
// moved by one affine map per part, V = A_k v + b_k. A map is the 3x4 matrix [A_k | b_k],
// row-major (A row 0, b 0, A row 1, b 1, ...). Maps are given in double; the Vulkan backend
// computes in float (12 floats per part per item go to the device), the CPU backend poses
// and reduces in double (renders in float).
using AffineMap = std::array<double, 12>;

struct PosedItem {
  uint32_t model = 0;       // index into scene.models (must have rest vertices and parts)
  uint32_t mask = 0;        // index into scene.masks (unused with LossKind::None)
  uint32_t map_offset = 0;  // first of this item's maps (one per part of its model)
  float weight = 1.0f;      // as RasterItem::weight
  std::array<float, 4> K{};  // fx, fy, cx, cy in mask pixels
};

// Per item and part, sums over the part's vertices i (v_i the rest vertex, V_i = (X, Y, Z)
// the posed one, g_i = dE/dV_i, (U_i, V_i) the projection of V_i by the call's
// `sum_camera` (fx, fy, cx, cy): U = fx X / Z + cx, V = fy Y / Z + cy). 3x4 matrices
// row-major like AffineMap:
struct PartSums {
  AffineMap grad{};  // G = sum_i g_i [v_i; 1]^T = dE/d[A_k | b_k] (0 without gradients)
  AffineMap du{};    // JU = sum_i dU_i/dV_i [v_i; 1]^T = d(sum U)/d[A_k | b_k]
  AffineMap dv{};    // JV likewise for sum V
  std::array<double, 2> uv{};  // sum_i U_i, sum_i V_i
};

struct PosedResult {
  std::vector<float> energy;      // per item
  std::vector<PartSums> parts;    // at the items' map offsets (the maps' layout)
  std::vector<float> silhouette;  // as RasterResult
  uint64_t pairs = 0, pairs_within = 0;
  uint32_t bin_regrows = 0, submissions = 0;  // submissions: the CPU path's chunks
};

struct RasterOptions {
  float sigma = 1e-4f;
  LossKind loss = LossKind::Mask;
  bool gradients = true;    // compute dE/dV
  bool silhouette = false;  // return S (tests, pictures, debugging)
  // Vulkan: at most this many items per submission (0: as many as the device limits and
  // the memory budget allow); the CPU posed path: at most this many items per chunk (0: up
  // to 2^21 posed vertices each). For tests of the splitting and for tuning.
  uint32_t max_items_per_submission = 0;
};

// Results of one call. Gradients have the layout of the input vertices (x, y, z per vertex,
// at the items' vertex offsets); silhouettes are item-major, H x W each.
struct RasterResult {
  std::vector<float> energy;
  std::vector<float> grad;
  std::vector<float> silhouette;
  // Work counters, for benchmarks: pixel-face pairs within the blur-expanded face boxes
  // evaluated forward (and again backward), bin regrows, submissions.
  uint64_t pairs = 0;
  uint64_t pairs_within = 0;  // of the pairs, those within the blur radius (CPU backend only)
  uint32_t bin_regrows = 0;
  uint32_t submissions = 0;
};

struct HardResult {
  std::vector<uint8_t> coverage;  // per item H x W, 1 where a face covers the pixel centre
  std::vector<int32_t> face;      // nearest face id, -1 where none
  std::vector<float> depth;       // its depth (camera z, cm), +inf where none
};

class Rasterizer {
 public:
  virtual ~Rasterizer() = default;
  virtual std::string name() const = 0;  // "cpu" or "vulkan (<device>)"
  // The host threads the renderer computes on (the CPU backend's; 0 for a device's).
  virtual unsigned host_threads() const { return 0; }
  // Validates and keeps the scene (the Vulkan backend uploads it once). Throws
  // hoifit::Error(BadInput) naming the problem (sizes, indices, non-finite values).
  virtual void set_scene(std::shared_ptr<const RasterScene> scene) = 0;
  // vertices: 3 floats per vertex, the items' meshes at their offsets.
  virtual RasterResult render(const std::vector<RasterItem>& items,
                              const std::vector<float>& vertices,
                              const RasterOptions& options) = 0;
  virtual HardResult render_hard(const std::vector<RasterItem>& items,
                                 const std::vector<float>& vertices) = 0;
  // The posed path: each item's vertices are posed from its maps on the backend (the
  // device for Vulkan), rendered as render() renders them, and only the energies and the
  // per-part sums come back. maps: the items' maps at their offsets. An item with a
  // non-finite map (or one that overflows float, on Vulkan) gets a NaN energy and NaN sums.
  // options.gradients false: PartSums::grad stays 0 (the other sums are computed).
  virtual PosedResult render_posed(const std::vector<PosedItem>& items,
                                   const std::vector<AffineMap>& maps,
                                   const std::array<double, 4>& sum_camera,
                                   const RasterOptions& options) = 0;
};

// threads = 0: all hardware threads.
std::unique_ptr<Rasterizer> make_cpu_rasterizer(unsigned threads = 0);
// device = -1: automatic choice (or HOIFIT_DEVICE). Throws hoifit::Error(NoDevice) when
// there is no usable Vulkan device.
std::unique_ptr<Rasterizer> make_vulkan_rasterizer(int device = -1);

// Checks a call against the scene: model/mask indices, vertex ranges (within the array, and,
// when gradients are asked for, no two items on the same vertices), positive finite
// intrinsics, finite weights, a positive finite sigma. Throws hoifit::Error(BadInput).
// (Non-finite vertices are not an error: see RasterResult.)
void validate_raster_call(const RasterScene& scene, const std::vector<RasterItem>& items,
                          const std::vector<float>& vertices, const RasterOptions& options);
void validate_raster_scene(const RasterScene& scene);
// The same for render_posed: also that each item's model has rest vertices and parts, its
// maps lie within `maps` (no two items on the same maps), and the sum camera is finite.
void validate_posed_call(const RasterScene& scene, const std::vector<PosedItem>& items,
                         const std::vector<AffineMap>& maps,
                         const std::array<double, 4>& sum_camera, const RasterOptions& options);

// The derived constants, as both backends use them.
struct RasterConstants {
  float blur2;        // sigma * ln(1/1e-4 - 1)
  float ndc_scale2;   // (2 / min(W, H))^2
  float blur_pixels;  // conservative box expansion, pixels
};
RasterConstants raster_constants(uint32_t width, uint32_t height, float sigma);

}  // namespace hoifit
