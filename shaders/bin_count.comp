#version 450
#extension GL_GOOGLE_include_directive : require
// Binning, stage 1 of 3. Per item, its faces are split into BIN_SEGMENTS contiguous
// segments, one lane each; lane k counts, serially and in face order, how many of its
// faces touch each tile: seg_counts[item][tile][k]. Serial per lane so that the final bins
// come out in face order (deterministic) without atomics or sorting; the work per lane is a
// few entries per face of its segment.
#include "raster_shader_common.glsl"
layout(local_size_x = 32) in;  // == BIN_SEGMENTS

layout(std430, binding = 0) readonly buffer Items { ItemDesc items[]; };
layout(std430, binding = 1) readonly buffer Models { ModelDesc models[]; };
layout(std430, binding = 2) readonly buffer FaceIn { FaceData faces[]; };
layout(std430, binding = 3) buffer SegCounts { uint seg_counts[]; };

void main() {
  uint item = gl_WorkGroupID.x;
  uint k = gl_LocalInvocationID.x;
  uint tiles = tile_count_total();
  uint base = item * tiles * BIN_SEGMENTS;
  for (uint t = 0u; t < tiles; ++t) seg_counts[base + t * BIN_SEGMENTS + k] = 0u;
  uint face_count = models[items[item].model].face_count;
  uint per = (face_count + BIN_SEGMENTS - 1u) / BIN_SEGMENTS;
  uint end = min(face_count, (k + 1u) * per);
  for (uint f = k * per; f < end; ++f) {
    FaceData fd = faces[item * P.face_stride + f];
    ivec4 r = tile_rect(fd.rect_min, fd.rect_max);
    for (int ty = r.y; ty <= r.w; ++ty)
      for (int tx = r.x; tx <= r.z; ++tx)
        seg_counts[base + (uint(ty) * P.tiles_x + uint(tx)) * BIN_SEGMENTS + k] += 1u;
  }
}
