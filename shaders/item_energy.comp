#version 450
#extension GL_GOOGLE_include_directive : require
// Stage 8: per item: the energy, the sum of its tiles' energies in a fixed tree order,
// times weight / (W H).
#include "raster_shader_common.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Items { ItemDesc items[]; };
layout(std430, binding = 1) readonly buffer TileResult { float tile_result[]; };
layout(std430, binding = 2) writeonly buffer Energy { float energy[]; };

shared float partial[64];

void main() {
  uint item = gl_WorkGroupID.x;
  uint lane = gl_LocalInvocationID.x;
  uint tiles = tile_count_total();
  float s = 0.0;
  for (uint t = lane; t < tiles; t += 64u) s += tile_result[2u * (item * tiles + t)];
  partial[lane] = s;
  barrier();
  for (uint step = 32u; step > 0u; step >>= 1u) {
    if (lane < step) partial[lane] += partial[lane + step];
    barrier();
  }
  if (lane == 0u) {
    float scale = items[item].weight / (float(P.width) * float(P.height));
    energy[item] = P.loss == LOSS_NONE ? 0.0 : partial[0] * scale;
  }
}
