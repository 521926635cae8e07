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

struct RasterOptions {
  float sigma = 1e-4f;
  LossKind loss = LossKind::Mask;
  bool gradients = true;    // compute dE/dV
  bool silhouette = false;  // return S (tests, pictures, debugging)
  // Vulkan: at most this many items per submission (0: as many as the device limits and
  // the memory budget allow). For tests of the splitting and for tuning.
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
  // Validates and keeps the scene (the Vulkan backend uploads it once). Throws
  // hoifit::Error(BadInput) naming the problem (sizes, indices, non-finite values).
  virtual void set_scene(std::shared_ptr<const RasterScene> scene) = 0;
  // vertices: 3 floats per vertex, the items' meshes at their offsets.
  virtual RasterResult render(const std::vector<RasterItem>& items,
                              const std::vector<float>& vertices,
                              const RasterOptions& options) = 0;
  virtual HardResult render_hard(const std::vector<RasterItem>& items,
                                 const std::vector<float>& vertices) = 0;
};

// threads = 0: all hardware threads.
std::unique_ptr<Rasterizer> make_cpu_rasterizer(unsigned threads = 0);
// device = -1: automatic choice (or HOIFIT_DEVICE). Throws hoifit::Error(NoDevice) when
// there is no usable Vulkan device.
std::unique_ptr<Rasterizer> make_vulkan_rasterizer(int device = -1);

// Checks a call against the scene: model/mask indices, vertex ranges, positive finite
// intrinsics, finite weights, a positive finite sigma. Throws hoifit::Error(BadInput).
// (Non-finite vertices are not an error: see RasterResult.)
void validate_raster_call(const RasterScene& scene, const std::vector<RasterItem>& items,
                          const std::vector<float>& vertices, const RasterOptions& options);
void validate_raster_scene(const RasterScene& scene);

// The derived constants, as both backends use them.
struct RasterConstants {
  float blur2;        // sigma * ln(1/1e-4 - 1)
  float ndc_scale2;   // (2 / min(W, H))^2
  float blur_pixels;  // conservative box expansion, pixels
};
RasterConstants raster_constants(uint32_t width, uint32_t height, float sigma);

}  // namespace hoifit
