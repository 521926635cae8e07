// kernels/raster_shader_common.glsl: declarations shared by the renderer's shaders (GLSL
// only): the push constants and helpers for the per-item scratch layout. The layout of every
// buffer is described in src/vulkan/raster_vk.cpp.
#ifndef HOIFIT_RASTER_SHADER_COMMON_GLSL
#define HOIFIT_RASTER_SHADER_COMMON_GLSL
#include "prelude.glsl"
#include "raster_types.glsl"
#include "raster_math.glsl"

layout(push_constant) uniform Push { RasterParams P; };

uint tile_count_total() { return P.tiles_x * P.tiles_y; }
bool rect_empty(ivec4 r) { return r.x > r.z || r.y > r.w; }
// Tile rectangle (inclusive) of a face's pixel rectangle.
ivec4 tile_rect(ivec2 rmin, ivec2 rmax) {
  if (rmin.x > rmax.x || rmin.y > rmax.y) return ivec4(1, 1, 0, 0);
  return ivec4(rmin / TILE, rmax / TILE);
}
#endif
