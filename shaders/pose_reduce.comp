#version 450
#extension GL_GOOGLE_include_directive : require
// Posed path, last stage: per (part, item), one workgroup: the part's reductions G, JU, JV,
// SU, SV (kernels/pose_math.glsl) over its vertex range. Lane l adds vertices begin + l,
// begin + l + 64, ... in order (with Kahan's compensation), then the 64 lane sums are added
// in a fixed tree: no atomics, the same bits every run.
#include "pose_shader_common.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Items { ItemDesc items[]; };
layout(std430, binding = 1) readonly buffer PoseModels { PoseModelDesc pose_models[]; };
layout(std430, binding = 2) readonly buffer PartRanges { uint part_ranges[]; };
layout(std430, binding = 3) readonly buffer Rest { float rest[]; };
layout(std430, binding = 4) readonly buffer Posed { float posed[]; };
layout(std430, binding = 5) readonly buffer VertexGrad { float vertex_grad[]; };
layout(std430, binding = 6) writeonly buffer Sums { float sums[]; };

shared PartSums partial[64];

void main() {
  uint part = gl_WorkGroupID.x;
  uint item = gl_WorkGroupID.y;
  uint lane = gl_LocalInvocationID.x;
  ItemDesc it = items[item];
  PoseModelDesc m = pose_models[it.model];
  if (part >= m.part_count) return;  // the same for the whole workgroup
  uint begin = part_ranges[2u * (m.part_offset + part)];
  uint end = part_ranges[2u * (m.part_offset + part) + 1u];
  bool gradients = (PP.flags & POSE_FLAG_GRADIENTS) != 0u;
  PartSums s = part_sums_zero();
  PartSums c = part_sums_zero();  // Kahan compensation of the lane's sequential sums
  for (uint v = begin + lane; v < end; v += 64u) {
    uint r = 3u * (m.rest_offset + v);
    uint o = 3u * (it.vertex_offset + v);
    vec3 g = gradients ? vec3(vertex_grad[o], vertex_grad[o + 1u], vertex_grad[o + 2u]) : vec3(0.0);
    part_sums_add_vertex(s, c, vec3(rest[r], rest[r + 1u], rest[r + 2u]),
                         vec3(posed[o], posed[o + 1u], posed[o + 2u]), g, PP.camera);
  }
  partial[lane] = part_sums_finish(s, c);
  barrier();
  for (uint step = 32u; step > 0u; step >>= 1u) {
    if (lane < step) partial[lane] = part_sums_plus(partial[lane], partial[lane + step]);
    barrier();
  }
  if (lane != 0u) return;
  PartSums t = partial[0];
  uint at = POSE_SUMS_FLOATS * (item * PP.part_stride + part);
  vec4 rows[9] = vec4[9](t.g0, t.g1, t.g2, t.u0, t.u1, t.u2, t.v0, t.v1, t.v2);
  for (uint k = 0u; k < 9u; ++k) {
    sums[at + 4u * k] = rows[k].x;
    sums[at + 4u * k + 1u] = rows[k].y;
    sums[at + 4u * k + 2u] = rows[k].z;
    sums[at + 4u * k + 3u] = rows[k].w;
  }
  sums[at + 36u] = t.uv.x;
  sums[at + 37u] = t.uv.y;
  sums[at + 38u] = 0.0;
  sums[at + 39u] = 0.0;
}
