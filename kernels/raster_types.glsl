// kernels/raster_types.glsl: the plain-data structs at the renderer's backend boundary.
// Valid GLSL (std430 / push-constant layout) and valid C++; the C++ side static_asserts
// the layout (src/cpu/kernels.hpp). Keep 4-byte scalars, real2/ivec2 at 8-byte offsets and
// real4 at 16-byte offsets, so that std430 and C++ place every member alike.
#ifndef HOIFIT_RASTER_TYPES_GLSL
#define HOIFIT_RASTER_TYPES_GLSL

// Tiles are TILE x TILE pixels; faces are binned per tile in face-index order.
const int TILE = 16;
// The Vulkan binning splits each item's faces into this many segments, one lane each.
const uint BIN_SEGMENTS = 32u;

const uint LOSS_MASK = 0u;  // 0.3*P(S-M)^2 + 0.6*M(S-M)^2 + 0.1*(S-M)^2, P = [S > 0]
const uint LOSS_MSE = 1u;   // (S-M)^2
const uint LOSS_NONE = 2u;  // forward only, no target

const uint FLAG_WRITE_SILHOUETTE = 1u;
const uint FLAG_GRADIENTS = 2u;

// Batch-wide parameters (push constants on Vulkan). 56 bytes.
struct RasterParams {
  uint width;          // mask width in pixels
  uint height;         // mask height in pixels
  uint tiles_x;        // ceil(width / TILE)
  uint tiles_y;        // ceil(height / TILE)
  uint item_count;     // items in this submission
  uint face_stride;    // per-item stride of face-indexed buffers (max faces of a model)
  uint bin_capacity;   // per-item capacity of the tile bins, in entries
  real sigma;          // SoftRas sigma (NDC^2 units)
  real inv_sigma;      // 1 / sigma
  real blur2;          // blur radius on the squared distance: sigma * ln(1/1e-4 - 1)
  real ndc_scale2;     // (2 / min(width, height))^2: pixel^2 -> NDC^2
  real blur_pixels;    // sqrt(blur2 / ndc_scale2) + 0.02: conservative box expansion (pixels)
  uint loss;           // LOSS_*
  uint flags;          // FLAG_*
};

// One item: a posed mesh of model `model`, seen with intrinsics K = (fx, fy, cx, cy) in
// mask pixels, compared with mask `mask`. 32 bytes.
struct ItemDesc {
  uint model;
  uint mask;
  uint vertex_offset;  // first vertex of this item in the vertex buffer (in vertices)
  real weight;         // the item's energy is weight * mean over its pixels
  real4 K;
};

// A model's topology inside the concatenated face and adjacency buffers. 16 bytes.
struct ModelDesc {
  uint face_offset;    // first face (3 uints each) in the face buffer
  uint face_count;
  uint vertex_count;
  uint adj_offset;     // first entry of this model's vertex->corner CSR (vertex_count+1 starts)
};

// A face after projection: its 2D vertices in pixels and its conservative pixel rectangle
// (inclusive; empty, min > max, when the face is skipped or off screen). 40 bytes.
struct FaceData {
  real2 p0;
  real2 p1;
  real2 p2;
  ivec2 rect_min;
  ivec2 rect_max;
};

#endif
