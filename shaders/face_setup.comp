#version 450
#extension GL_GOOGLE_include_directive : require
// Stage 1: per (face, item): project the face and compute its conservative pixel rectangle
// (kernels: project_point, face_pixel_rect). Faces past the model's count are left empty.
#include "raster_shader_common.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Items { ItemDesc items[]; };
layout(std430, binding = 1) readonly buffer Models { ModelDesc models[]; };
layout(std430, binding = 2) readonly buffer Faces { uint face_index[]; };
layout(std430, binding = 3) readonly buffer Vertices { float vertices[]; };
layout(std430, binding = 4) writeonly buffer FaceOut { FaceData faces[]; };

vec3 vertex_at(uint i) { return vec3(vertices[3u * i], vertices[3u * i + 1u], vertices[3u * i + 2u]); }

void main() {
  uint item = gl_WorkGroupID.y;
  uint f = gl_GlobalInvocationID.x;
  if (f >= P.face_stride) return;
  ItemDesc it = items[item];
  ModelDesc m = models[it.model];
  FaceData fd;
  fd.p0 = vec2(0.0);
  fd.p1 = vec2(0.0);
  fd.p2 = vec2(0.0);
  fd.rect_min = ivec2(0);
  fd.rect_max = ivec2(-1);
  if (f < m.face_count) {
    uint base = 3u * (m.face_offset + f);
    vec3 q0 = project_point(vertex_at(it.vertex_offset + face_index[base]), it.K);
    vec3 q1 = project_point(vertex_at(it.vertex_offset + face_index[base + 1u]), it.K);
    vec3 q2 = project_point(vertex_at(it.vertex_offset + face_index[base + 2u]), it.K);
    fd.p0 = q0.xy;
    fd.p1 = q1.xy;
    fd.p2 = q2.xy;
    face_pixel_rect(q0, q1, q2, P.ndc_scale2, P.blur_pixels, int(P.width), int(P.height),
                    fd.rect_min, fd.rect_max);
  }
  faces[item * P.face_stride + f] = fd;
}
