#version 450
#extension GL_GOOGLE_include_directive : require
// Stage 3: per item: exclusive prefix sum of the tile counts -> bin offsets; the total is
// the item's bin need, read back by the host (more than bin_capacity: grow and redo).
#include "raster_shader_common.glsl"
layout(local_size_x = 256) in;

layout(std430, binding = 0) buffer TileInfo { uint tile_info[]; };  // count, offset
layout(std430, binding = 1) writeonly buffer Status { uint bin_need[]; };

shared uint sums[256];

void main() {
  uint item = gl_WorkGroupID.x;
  uint lane = gl_LocalInvocationID.x;
  uint tiles = tile_count_total();
  uint base = item * tiles;
  uint running = 0u;
  for (uint start = 0u; start < tiles; start += 256u) {
    uint t = start + lane;
    uint v = t < tiles ? tile_info[2u * (base + t)] : 0u;
    sums[lane] = v;
    barrier();
    // Hillis-Steele inclusive scan over the block.
    for (uint step = 1u; step < 256u; step <<= 1u) {
      uint add = lane >= step ? sums[lane - step] : 0u;
      barrier();
      sums[lane] += add;
      barrier();
    }
    if (t < tiles) tile_info[2u * (base + t) + 1u] = running + sums[lane] - v;
    running += sums[255];
    barrier();
  }
  if (lane == 0u) bin_need[item] = running;
}
