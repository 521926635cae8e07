#version 450
#extension GL_GOOGLE_include_directive : require
// Hard mode, per (tile, item): binary coverage at pixel centres (kernels: covers) and the
// nearest face (perspective-correct depth; ties keep the lower face id).
#include "raster_shader_common.glsl"
layout(local_size_x = 32) in;

layout(std430, binding = 0) readonly buffer Items { ItemDesc items[]; };
layout(std430, binding = 1) readonly buffer Models { ModelDesc models[]; };
layout(std430, binding = 2) readonly buffer Faces { uint face_index[]; };
layout(std430, binding = 3) readonly buffer Vertices { float vertices[]; };
layout(std430, binding = 4) readonly buffer FaceIn { FaceData faces[]; };
layout(std430, binding = 5) readonly buffer TileInfo { uint tile_info[]; };
layout(std430, binding = 6) readonly buffer Bins { uint bins[]; };
layout(std430, binding = 7) writeonly buffer HardOut { uint hard_out[]; };  // face+1, depth bits

const uint PIX = 8u;

void main() {
  uint item = gl_WorkGroupID.z;
  uint lane = gl_LocalInvocationID.x;
  uint tile = gl_WorkGroupID.y * P.tiles_x + gl_WorkGroupID.x;
  uint info = 2u * (item * tile_count_total() + tile);
  uint count = tile_info[info];
  uint offset = tile_info[info + 1u];
  if (offset + count > P.bin_capacity) count = 0u;
  uint bin_base = item * P.bin_capacity + offset;
  ItemDesc it = items[item];
  ModelDesc m = models[it.model];
  int px = int(gl_WorkGroupID.x) * TILE + int(lane % 16u);
  int py0 = int(gl_WorkGroupID.y) * TILE + int(lane / 16u);
  float best[PIX];
  int best_face[PIX];
  for (uint k = 0u; k < PIX; ++k) {
    best[k] = 0.0;
    best_face[k] = -1;
  }
  for (uint e = 0u; e < count; ++e) {
    uint f = bins[bin_base + e];
    FaceData fd = faces[item * P.face_stride + f];
    if (px < fd.rect_min.x || px > fd.rect_max.x) continue;
    uint base = 3u * (m.face_offset + f);
    float z0 = vertices[3u * (it.vertex_offset + face_index[base]) + 2u];
    float z1 = vertices[3u * (it.vertex_offset + face_index[base + 1u]) + 2u];
    float z2 = vertices[3u * (it.vertex_offset + face_index[base + 2u]) + 2u];
    for (uint k = 0u; k < PIX; ++k) {
      int py = py0 + 2 * int(k);
      if (py < fd.rect_min.y || py > fd.rect_max.y) continue;
      vec2 p = vec2(float(px) + 0.5, float(py) + 0.5);
      if (!covers(p, fd.p0, fd.p1, fd.p2)) continue;
      float z = perspective_depth(p, fd.p0, fd.p1, fd.p2, z0, z1, z2);
      if (best_face[k] < 0 || z < best[k]) {
        best[k] = z;
        best_face[k] = int(f);
      }
    }
  }
  for (uint k = 0u; k < PIX; ++k) {
    int py = py0 + 2 * int(k);
    if (px >= int(P.width) || py >= int(P.height)) continue;
    uint o = 2u * (item * P.width * P.height + uint(py) * P.width + uint(px));
    hard_out[o] = uint(best_face[k] + 1);
    hard_out[o + 1u] = floatBitsToUint(best[k]);
  }
}
