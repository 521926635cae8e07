#version 450
#extension GL_GOOGLE_include_directive : require
// Stage 5: per (tile, item), forward and backward of the soft silhouette.
// Forward: each of the 32 lanes owns 8 pixels of the 16 x 16 tile (column lane % 16, rows
// lane / 16 + 2k); the tile's faces are staged CHUNK at a time in shared memory and each
// pixel multiplies (1 - D_j) in face order (kernels: signed_distance2, soft_probability).
// Loss per pixel (pixel_loss); the tile's energy is summed in lane order.
// Backward: the pixels with a non-zero dE/dS * T are compacted in order; each lane then
// takes bin entries and sums its face's gradient over those pixels into the entry's slot.
// No float atomics anywhere: every slot has one writer.
#include "raster_shader_common.glsl"
layout(local_size_x = 32) in;

layout(std430, binding = 0) readonly buffer Items { ItemDesc items[]; };
layout(std430, binding = 1) readonly buffer Masks { float masks[]; };
layout(std430, binding = 2) readonly buffer FaceIn { FaceData faces[]; };
layout(std430, binding = 3) readonly buffer TileInfo { uint tile_info[]; };
layout(std430, binding = 4) readonly buffer Bins { uint bins[]; };
layout(std430, binding = 5) writeonly buffer SlotGrad { float slot_grad[]; };
layout(std430, binding = 6) writeonly buffer TileResult { float tile_result[]; };  // energy, active
layout(std430, binding = 7) writeonly buffer Silhouette { float silhouette[]; };

const uint PIX = 8u;  // pixels per lane
shared vec2 s_p0[32];
shared vec2 s_p1[32];
shared vec2 s_p2[32];
shared ivec4 s_rect[32];
shared float s_energy[32];
shared uint s_active_count[32];
shared uint s_active_pixel[256];
shared float s_active_g[256];

void main() {
  uint item = gl_WorkGroupID.z;
  uint lane = gl_LocalInvocationID.x;
  uint tile = gl_WorkGroupID.y * P.tiles_x + gl_WorkGroupID.x;
  uint info = 2u * (item * tile_count_total() + tile);
  uint count = tile_info[info];
  uint offset = tile_info[info + 1u];
  bool overflow = offset + count > P.bin_capacity;  // uniform; the host redoes the batch
  if (overflow) count = 0u;
  uint bin_base = item * P.bin_capacity + offset;
  ItemDesc it = items[item];

  int x0 = int(gl_WorkGroupID.x) * TILE;
  int y0 = int(gl_WorkGroupID.y) * TILE;
  int px = x0 + int(lane % 16u);
  int py0 = y0 + int(lane / 16u);

  float T[PIX];
  for (uint k = 0u; k < PIX; ++k) T[k] = 1.0;

  for (uint start = 0u; start < count; start += 32u) {
    if (start + lane < count) {
      FaceData fd = faces[item * P.face_stride + bins[bin_base + start + lane]];
      s_p0[lane] = fd.p0;
      s_p1[lane] = fd.p1;
      s_p2[lane] = fd.p2;
      s_rect[lane] = ivec4(fd.rect_min, fd.rect_max);
    }
    barrier();
    uint n = min(32u, count - start);
    for (uint j = 0u; j < n; ++j) {
      ivec4 r = s_rect[j];
      if (px < r.x || px > r.z) continue;
      vec2 a = s_p0[j];
      vec2 b = s_p1[j];
      vec2 c = s_p2[j];
      for (uint k = 0u; k < PIX; ++k) {
        int py = py0 + 2 * int(k);
        if (py < r.y || py > r.w) continue;
        vec2 p = vec2(float(px) + 0.5, float(py) + 0.5);
        float d = signed_distance2(p, a, b, c) * P.ndc_scale2;
        if (d <= P.blur2) {
          float D;
          float Dc;
          soft_probability(d, P.inv_sigma, D, Dc);
          T[k] *= Dc;
        }
      }
    }
    barrier();
  }

  // Loss per pixel.
  bool has_loss = P.loss != LOSS_NONE;
  float scale = it.weight / (float(P.width) * float(P.height));
  float energy = 0.0;
  float g[PIX];
  uint n_active = 0u;
  for (uint k = 0u; k < PIX; ++k) {
    int py = py0 + 2 * int(k);
    g[k] = 0.0;
    if (px >= int(P.width) || py >= int(P.height)) continue;
    uint pixel = uint(py) * P.width + uint(px);
    float S = 1.0 - T[k];
    if (has_loss) {
      float dloss;
      energy += pixel_loss(S, masks[it.mask * P.width * P.height + pixel], P.loss, dloss);
      g[k] = dloss * scale * T[k];
      if (g[k] != 0.0) ++n_active;
    }
    if ((P.flags & FLAG_WRITE_SILHOUETTE) != 0u)
      silhouette[item * P.width * P.height + pixel] = S;
  }
  s_energy[lane] = energy;
  s_active_count[lane] = n_active;
  barrier();
  uint before = 0u;
  uint total_active = 0u;
  for (uint k = 0u; k < 32u; ++k) {
    before += k < lane ? s_active_count[k] : 0u;
    total_active += s_active_count[k];
  }
  if (lane == 0u) {
    float e = 0.0;
    for (uint k = 0u; k < 32u; ++k) e += s_energy[k];
    tile_result[2u * (item * tile_count_total() + tile)] = e;
    bool backward = (P.flags & FLAG_GRADIENTS) != 0u && has_loss;
    tile_result[2u * (item * tile_count_total() + tile) + 1u] =
        backward ? float(total_active) : 0.0;
  }
  if ((P.flags & FLAG_GRADIENTS) == 0u || !has_loss || total_active == 0u) return;  // uniform

  // Ordered compaction of the active pixels (local index ty * 16 + tx, and g).
  for (uint k = 0u; k < PIX; ++k) {
    if (g[k] == 0.0) continue;
    s_active_pixel[before] = (lane / 16u + 2u * k) * 16u + lane % 16u;
    s_active_g[before] = g[k];
    ++before;
  }
  barrier();

  for (uint e = lane; e < count; e += 32u) {
    FaceData fd = faces[item * P.face_stride + bins[bin_base + e]];
    vec2 g0 = vec2(0.0);
    vec2 g1 = vec2(0.0);
    vec2 g2 = vec2(0.0);
    for (uint j = 0u; j < total_active; ++j) {
      uint lp = s_active_pixel[j];
      int x = x0 + int(lp % 16u);
      int y = y0 + int(lp / 16u);
      if (x < fd.rect_min.x || x > fd.rect_max.x || y < fd.rect_min.y || y > fd.rect_max.y)
        continue;
      vec2 p = vec2(float(x) + 0.5, float(y) + 0.5);
      float d = signed_distance2(p, fd.p0, fd.p1, fd.p2) * P.ndc_scale2;
      if (d > P.blur2) continue;
      float D;
      float Dc;
      soft_probability(d, P.inv_sigma, D, Dc);
      signed_distance2_grad(p, fd.p0, fd.p1, fd.p2, -s_active_g[j] * D * P.inv_sigma * P.ndc_scale2,
                            g0, g1, g2);
    }
    uint slot = 6u * (bin_base + e);
    slot_grad[slot] = g0.x;
    slot_grad[slot + 1u] = g0.y;
    slot_grad[slot + 2u] = g1.x;
    slot_grad[slot + 3u] = g1.y;
    slot_grad[slot + 4u] = g2.x;
    slot_grad[slot + 5u] = g2.y;
  }
}
