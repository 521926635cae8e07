#version 450
#extension GL_GOOGLE_include_directive : require
// Posed path, stage 0: per (vertex, item): the posed vertex V = A_k v + b_k from its part's
// map (kernels: pose_point), written where face_setup and vertex_grad read an item's
// vertices (ItemDesc::vertex_offset).
#include "pose_shader_common.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Items { ItemDesc items[]; };
layout(std430, binding = 1) readonly buffer PoseModels { PoseModelDesc pose_models[]; };
layout(std430, binding = 2) readonly buffer Rest { float rest[]; };
layout(std430, binding = 3) readonly buffer VertexPart { uint vertex_part[]; };
layout(std430, binding = 4) readonly buffer Maps { vec4 maps[]; };
layout(std430, binding = 5) writeonly buffer Posed { float posed[]; };

void main() {
  uint item = gl_WorkGroupID.y;
  uint v = gl_GlobalInvocationID.x;
  ItemDesc it = items[item];
  PoseModelDesc m = pose_models[it.model];
  if (v >= m.vertex_count) return;
  uint r = m.rest_offset + v;
  uint map = 3u * (item * PP.part_stride + vertex_part[r]);
  vec3 V = pose_point(maps[map], maps[map + 1u], maps[map + 2u],
                      vec3(rest[3u * r], rest[3u * r + 1u], rest[3u * r + 2u]));
  uint o = 3u * (it.vertex_offset + v);
  posed[o] = V.x;
  posed[o + 1u] = V.y;
  posed[o + 2u] = V.z;
}
