#version 450
#extension GL_GOOGLE_include_directive : require
// Stage 2: per (tile, item): how many faces' tile rectangles contain the tile.
#include "raster_shader_common.glsl"
layout(local_size_x = 32) in;  // == CHUNK

layout(std430, binding = 0) readonly buffer Items { ItemDesc items[]; };
layout(std430, binding = 1) readonly buffer Models { ModelDesc models[]; };
layout(std430, binding = 2) readonly buffer FaceIn { FaceData faces[]; };
layout(std430, binding = 3) readonly buffer ChunkIn { ivec4 chunk_rects[]; };
layout(std430, binding = 4) writeonly buffer TileInfo { uint tile_info[]; };  // count, offset

shared uint total;

void main() {
  uint item = gl_WorkGroupID.z;
  ivec2 t = ivec2(gl_WorkGroupID.xy);
  uint lane = gl_LocalInvocationID.x;
  uint face_count = models[items[item].model].face_count;
  if (lane == 0u) total = 0u;
  barrier();
  uint count = 0u;
  uint chunks = (face_count + uint(CHUNK) - 1u) / uint(CHUNK);
  for (uint c = 0u; c < chunks; ++c) {
    ivec4 cr = chunk_rects[item * chunks_per_item() + c];
    if (t.x < cr.x || t.x > cr.z || t.y < cr.y || t.y > cr.w) continue;
    uint f = c * uint(CHUNK) + lane;
    if (f >= face_count) continue;
    FaceData fd = faces[item * P.face_stride + f];
    ivec4 r = tile_rect(fd.rect_min, fd.rect_max);
    if (t.x >= r.x && t.x <= r.z && t.y >= r.y && t.y <= r.w) ++count;
  }
  atomicAdd(total, count);  // integer: the sum does not depend on order
  barrier();
  if (lane == 0u) {
    uint tile = uint(t.y) * P.tiles_x + uint(t.x);
    tile_info[2u * (item * tile_count_total() + tile)] = total;
  }
}
