#version 450
#extension GL_GOOGLE_include_directive : require
// Binning, stage 2 of 3, per item: each tile's count (the sum over segments) and offset
// (a prefix sum over tiles in row-major order); the segments' counts become their write
// cursors (tile offset + the counts of the lower segments). The item's total and its
// largest tile go back to the host: a total above bin_capacity means grow and redo. Such an
// item's tiles are then left empty (count and offset 0): bin_fill writes none of its bins,
// and the stages after it must not read them (unwritten entries would index faces out of
// range: undefined on a GPU without robust buffer access, where lavapipe clamps).
#include "raster_shader_common.glsl"
layout(local_size_x = 256) in;

layout(std430, binding = 0) buffer SegCounts { uint seg_counts[]; };
layout(std430, binding = 1) writeonly buffer TileInfo { uint tile_info[]; };  // count, offset
layout(std430, binding = 2) writeonly buffer Status { uint bin_status[]; };   // need, max tile

shared uint sums[256];
shared uint largest[256];

void main() {
  uint item = gl_WorkGroupID.x;
  uint lane = gl_LocalInvocationID.x;
  uint tiles = tile_count_total();
  uint base = item * tiles * BIN_SEGMENTS;
  uint running = 0u;
  uint max_count = 0u;
  for (uint start = 0u; start < tiles; start += 256u) {
    uint t = start + lane;
    uint count = 0u;
    if (t < tiles)
      for (uint k = 0u; k < BIN_SEGMENTS; ++k) count += seg_counts[base + t * BIN_SEGMENTS + k];
    max_count = max(max_count, count);
    sums[lane] = count;
    barrier();
    // Hillis-Steele inclusive scan over the block.
    for (uint step = 1u; step < 256u; step <<= 1u) {
      uint add = lane >= step ? sums[lane - step] : 0u;
      barrier();
      sums[lane] += add;
      barrier();
    }
    if (t < tiles) {
      uint offset = running + sums[lane] - count;
      tile_info[2u * (item * tiles + t)] = count;
      tile_info[2u * (item * tiles + t) + 1u] = offset;
      for (uint k = 0u; k < BIN_SEGMENTS; ++k) {
        uint at = base + t * BIN_SEGMENTS + k;
        uint c = seg_counts[at];
        seg_counts[at] = offset;
        offset += c;
      }
    }
    running += sums[255];
    barrier();
  }
  if (running > P.bin_capacity) {  // uniform: every lane has the same total
    for (uint t = lane; t < tiles; t += 256u) {  // the tiles this lane wrote above
      tile_info[2u * (item * tiles + t)] = 0u;
      tile_info[2u * (item * tiles + t) + 1u] = 0u;
    }
  }
  largest[lane] = max_count;
  barrier();
  if (lane == 0u) {
    for (uint k = 1u; k < 256u; ++k) max_count = max(max_count, largest[k]);
    bin_status[2u * item] = running;
    bin_status[2u * item + 1u] = max_count;
  }
}
