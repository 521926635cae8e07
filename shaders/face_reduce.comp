#version 450
#extension GL_GOOGLE_include_directive : require
// Stage 6: per (face, item): the face's gradient, summed over its tiles in row-major order;
// its slot in each tile's bin is found by binary search (bins are ascending).
#include "raster_shader_common.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Items { ItemDesc items[]; };
layout(std430, binding = 1) readonly buffer Models { ModelDesc models[]; };
layout(std430, binding = 2) readonly buffer FaceIn { FaceData faces[]; };
layout(std430, binding = 3) readonly buffer TileInfo { uint tile_info[]; };
layout(std430, binding = 4) readonly buffer Bins { uint bins[]; };
layout(std430, binding = 5) readonly buffer SlotGrad { float slot_grad[]; };
layout(std430, binding = 6) readonly buffer TileResult { float tile_result[]; };
layout(std430, binding = 7) writeonly buffer FaceGrad { float face_grad[]; };

void main() {
  uint item = gl_WorkGroupID.y;
  uint f = gl_GlobalInvocationID.x;
  if (f >= P.face_stride) return;
  float acc[6] = float[6](0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
  if (f < models[items[item].model].face_count) {
    FaceData fd = faces[item * P.face_stride + f];
    ivec4 r = tile_rect(fd.rect_min, fd.rect_max);
    for (int ty = r.y; ty <= r.w; ++ty)
      for (int tx = r.x; tx <= r.z; ++tx) {
        uint tile = uint(ty) * P.tiles_x + uint(tx);
        uint at = item * tile_count_total() + tile;
        if (tile_result[2u * at + 1u] == 0.0) continue;  // no active pixel: all zero
        uint lo = item * P.bin_capacity + tile_info[2u * at + 1u];
        uint hi = lo + tile_info[2u * at];
        if (lo == hi) continue;  // an overflowed item's emptied tile (bin_scan)
        while (lo < hi) {  // first entry >= f
          uint mid = (lo + hi) / 2u;
          if (bins[mid] < f) lo = mid + 1u; else hi = mid;
        }
        for (uint c = 0u; c < 6u; ++c) acc[c] += slot_grad[6u * lo + c];
      }
  }
  for (uint c = 0u; c < 6u; ++c) face_grad[6u * (item * P.face_stride + f) + c] = acc[c];
}
