#version 450
#extension GL_GOOGLE_include_directive : require
// Stage 7: per (vertex, item): the sum of its corners' gradients (model CSR, face order),
// through the projection (kernels: projection_grad) to dE/dV.
#include "raster_shader_common.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Items { ItemDesc items[]; };
layout(std430, binding = 1) readonly buffer Models { ModelDesc models[]; };
layout(std430, binding = 2) readonly buffer Adjacency { uint adjacency[]; };
layout(std430, binding = 3) readonly buffer Vertices { float vertices[]; };
layout(std430, binding = 4) readonly buffer FaceGrad { float face_grad[]; };
layout(std430, binding = 5) writeonly buffer GradOut { float grad_out[]; };

void main() {
  uint item = gl_WorkGroupID.y;
  uint v = gl_GlobalInvocationID.x;
  ItemDesc it = items[item];
  ModelDesc m = models[it.model];
  if (v >= m.vertex_count) return;
  vec2 g = vec2(0.0);
  uint begin = adjacency[m.adj_offset + v];
  uint end = adjacency[m.adj_offset + v + 1u];
  for (uint k = begin; k < end; ++k) {
    uint corner = adjacency[k];
    uint at = 6u * (item * P.face_stride + corner / 3u) + 2u * (corner % 3u);
    g += vec2(face_grad[at], face_grad[at + 1u]);
  }
  uint o = 3u * (it.vertex_offset + v);
  vec3 g3 = vec3(0.0);
  if (g != vec2(0.0))
    g3 = projection_grad(vec3(vertices[o], vertices[o + 1u], vertices[o + 2u]), it.K, g);
  grad_out[o] = g3.x;
  grad_out[o + 1u] = g3.y;
  grad_out[o + 2u] = g3.z;
}
