#version 450
#extension GL_GOOGLE_include_directive : require
// Binning, stage 3 of 3: lane k appends its segment's faces, in face order, at its cursors
// in the tiles they touch. Segments are in face order and so are the cursors within a tile:
// every tile's bin comes out ascending. Nothing is written when the item's bins overflow.
#include "raster_shader_common.glsl"
layout(local_size_x = 32) in;  // == BIN_SEGMENTS

layout(std430, binding = 0) readonly buffer Items { ItemDesc items[]; };
layout(std430, binding = 1) readonly buffer Models { ModelDesc models[]; };
layout(std430, binding = 2) readonly buffer FaceIn { FaceData faces[]; };
layout(std430, binding = 3) buffer SegCounts { uint seg_counts[]; };
layout(std430, binding = 4) readonly buffer Status { uint bin_status[]; };
layout(std430, binding = 5) writeonly buffer Bins { uint bins[]; };

void main() {
  uint item = gl_WorkGroupID.x;
  uint k = gl_LocalInvocationID.x;
  if (bin_status[2u * item] > P.bin_capacity) return;
  uint tiles = tile_count_total();
  uint base = item * tiles * BIN_SEGMENTS;
  uint face_count = models[items[item].model].face_count;
  uint per = (face_count + BIN_SEGMENTS - 1u) / BIN_SEGMENTS;
  uint end = min(face_count, (k + 1u) * per);
  for (uint f = k * per; f < end; ++f) {
    FaceData fd = faces[item * P.face_stride + f];
    ivec4 r = tile_rect(fd.rect_min, fd.rect_max);
    for (int ty = r.y; ty <= r.w; ++ty)
      for (int tx = r.x; tx <= r.z; ++tx) {
        uint at = base + (uint(ty) * P.tiles_x + uint(tx)) * BIN_SEGMENTS + k;
        bins[item * P.bin_capacity + seg_counts[at]] = f;
        seg_counts[at] += 1u;
      }
  }
}
