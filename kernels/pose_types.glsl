// kernels/pose_types.glsl: the plain-data structs of the renderer's posed path
// (Rasterizer::render_posed), at the backend boundary. Valid GLSL (std430 / push-constant
// layout) and valid C++ (layout static_asserted in src/cpu/pose_kernels.hpp); the same
// rules as kernels/raster_types.glsl.
//
// Buffers of the posed path (per item i of a submission, per part slot k < part_stride):
//   maps    12 floats at 12 (i part_stride + k): rows of the 3x4 map [A | b] of part k;
//           the posed vertex is V = A v + b, v the model's canonical (CAD-frame) vertex
//   sums    POSE_SUMS_FLOATS floats at POSE_SUMS_FLOATS (i part_stride + k): the part's
//           reductions, in the order of PartSums below
#ifndef HOIFIT_POSE_TYPES_GLSL
#define HOIFIT_POSE_TYPES_GLSL

const uint POSE_FLAG_GRADIENTS = 1u;  // the vertex gradients exist: reduce G
const uint POSE_SUMS_FLOATS = 40u;    // 38 used (G, JU, JV: 12 each; SU, SV), padded

// Push constants of pose_vertices.comp and pose_reduce.comp. 32 bytes.
struct PoseParams {
  uint item_count;     // items in this submission
  uint vertex_stride;  // per-item stride of the posed vertex buffer (max vertices of a model)
  uint part_stride;    // per-item stride of the map and sum buffers (max parts of a model)
  uint flags;          // POSE_FLAG_*
  real4 camera;        // fx, fy, cx, cy of the projected sums (full resolution)
};

// A model's posing data inside the concatenated buffers. 16 bytes.
struct PoseModelDesc {
  uint rest_offset;  // first vertex in the rest-vertex and vertex-part buffers
  uint part_offset;  // first part in the part-range buffer (2 uints per part: begin, end)
  uint part_count;   // 0: the model has no posing data
  uint vertex_count;
};

#endif
