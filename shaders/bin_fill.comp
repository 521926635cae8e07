#version 450
#extension GL_GOOGLE_include_directive : require
// Stage 4: per (tile, item): the ids of the faces touching the tile, ascending (an ordered
// compaction over each chunk), at the tile's offset in the item's bin region.
#include "raster_shader_common.glsl"
layout(local_size_x = 32) in;  // == CHUNK

layout(std430, binding = 0) readonly buffer Items { ItemDesc items[]; };
layout(std430, binding = 1) readonly buffer Models { ModelDesc models[]; };
layout(std430, binding = 2) readonly buffer FaceIn { FaceData faces[]; };
layout(std430, binding = 3) readonly buffer ChunkIn { ivec4 chunk_rects[]; };
layout(std430, binding = 4) readonly buffer TileInfo { uint tile_info[]; };
layout(std430, binding = 5) writeonly buffer Bins { uint bins[]; };

shared uint flags[32];

void main() {
  uint item = gl_WorkGroupID.z;
  ivec2 t = ivec2(gl_WorkGroupID.xy);
  uint lane = gl_LocalInvocationID.x;
  uint tile = uint(t.y) * P.tiles_x + uint(t.x);
  uint info = 2u * (item * tile_count_total() + tile);
  uint count = tile_info[info];
  uint offset = tile_info[info + 1u];
  if (offset + count > P.bin_capacity) return;  // overflow: the host grows the bins and redoes
  uint face_count = models[items[item].model].face_count;
  uint chunks = (face_count + uint(CHUNK) - 1u) / uint(CHUNK);
  uint out_base = item * P.bin_capacity + offset;
  for (uint c = 0u; c < chunks; ++c) {
    ivec4 cr = chunk_rects[item * chunks_per_item() + c];
    if (t.x < cr.x || t.x > cr.z || t.y < cr.y || t.y > cr.w) continue;  // uniform
    uint f = c * uint(CHUNK) + lane;
    bool hit = false;
    if (f < face_count) {
      FaceData fd = faces[item * P.face_stride + f];
      ivec4 r = tile_rect(fd.rect_min, fd.rect_max);
      hit = t.x >= r.x && t.x <= r.z && t.y >= r.y && t.y <= r.w;
    }
    flags[lane] = hit ? 1u : 0u;
    barrier();
    uint before = 0u;
    uint all = 0u;
    for (uint k = 0u; k < 32u; ++k) {
      before += k < lane ? flags[k] : 0u;
      all += flags[k];
    }
    if (hit) bins[out_base + before] = f;
    out_base += all;
    barrier();
  }
}
