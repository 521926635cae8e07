#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_EXT_control_flow_attributes : require
// Stage 3: per (tile, item), forward and backward of the soft silhouette.
//
// The 32 lanes of a 16 x 16 tile each own one column of 8 pixels; lanes 8k..8k+7 cover an
// 8 x 8 block. The tile's faces are staged 32 at a time in shared memory (their projected
// vertices); each subgroup then lists the staged faces that touch its pixels (list_faces)
// and loops over that list only, every lane computing the face's distance constants
// (kernels: face_geom). A branch that skips a face would not do: lavapipe runs both sides
// of a branch, uniform or not, with lanes masked (measured: `if (misses) continue` saved
// 4 %), but a loop ends when all its lanes do, so a subgroup of 8 (lavapipe) pays for the
// faces of its 8 x 8 block, not of the tile (an estimated 1.9x fewer pixel-face pairs on
// the benchmark mesh, from its faces' box sizes). On a GPU with 32-lane subgroups the list
// is the tile's.
// What costs on lavapipe (Mesa 22.3, profiled with perf on the JIT code): a load from shared
// memory inside the face loop is a scalar loop over the 8 lanes that tests each lane's mask
// and goes through memory, whatever the address (so a face in the list costs its list entry
// and two loads, not 14 values), and a subgroupAdd is such a loop too (the backward's 6 per face take
// ~10 % of the time); arithmetic is about a quarter of the samples.
// Forward: each pixel multiplies (1 - D_j) over the tile's faces in face order
// (signed_distance2, soft_probability); then the loss per pixel (pixel_loss) and the
// tile's energy, summed in lane order.
// Backward: the same loop over faces; each lane sums its pixels' contributions to the
// face's vertex gradient (signed_distance2_grad), the subgroup adds them (subgroupAdd), and
// the subgroups' partial sums are added in subgroup order into the face's bin slot. No float
// atomics: every slot has one writer and a fixed summation order.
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

const uint PIX = 8u;            // pixels per lane
const uint MAX_SUBGROUPS = 8u;  // the host requires a subgroup size >= 4
shared vec4 s_v01[32];  // (p0, p1)
shared vec2 s_v2[32];
shared ivec4 s_rect[32];
shared float s_energy[32];
shared uint s_active[32];
shared float s_part[32 * MAX_SUBGROUPS * 6];
shared uint s_list[32 * MAX_SUBGROUPS];

// Stages bin entries [start, start + 32) of the tile; returns how many there are.
uint stage_faces(uint bin_base, uint count, uint start, uint item) {
  uint lane = gl_LocalInvocationID.x;
  if (start + lane < count) {
    FaceData fd = faces[item * P.face_stride + bins[bin_base + start + lane]];
    s_v01[lane] = vec4(fd.p0, fd.p1);
    s_v2[lane] = fd.p2;
    s_rect[lane] = ivec4(fd.rect_min, fd.rect_max);
  }
  barrier();
  return min(32u, count - start);
}

// The distance constants of staged face j, computed by every lane: cheaper on lavapipe than
// loading them (a load from shared memory is a loop over the lanes there, ~35 % of the
// forward's time with 14 loaded values per face; 6 now).
FaceGeom staged(uint j) {
  vec4 v01 = s_v01[j];
  return face_geom(v01.xy, v01.zw, s_v2[j]);
}

bool misses(ivec4 r, ivec4 block) {
  return r.x > block.z || r.z < block.x || r.y > block.w || r.w < block.y;
}

// This subgroup's list: its i-th entry (list_faces fills it).
uint listed(uint i) { return s_list[32u * gl_SubgroupID + i]; }

// Lists, in staging order, the n staged faces whose rectangles touch this subgroup's pixel
// block: listed(i) for i < the returned count (uniform in the subgroup). With zero_parts,
// also clears this subgroup's backward partial sums of the faces left out (the reduction
// below reads every subgroup's partial of every face).
// The lanes step by the subgroup's active lanes in rank order (g_lanes, g_rank), not by
// gl_SubgroupSize and gl_SubgroupInvocationID: a subgroup may be partly filled (Intel's
// drivers report 32 lanes and may run 8 or 16), and a lane past the active ones would leave
// its faces out.
uint g_lanes, g_rank;

uint list_faces(uint n, ivec4 block, bool zero_parts) {
  uint base = 32u * gl_SubgroupID;
  uint m = 0u;
  for (uint first = 0u; first < n; first += g_lanes) {
    uint j = first + g_rank;
    bool keep = j < n && !misses(s_rect[j], block);
    uint at = m + subgroupExclusiveAdd(keep ? 1u : 0u);
    if (keep) s_list[base + at] = j;
    if (zero_parts && j < n && !keep)
      for (uint c = 0u; c < 6u; ++c) s_part[(j * MAX_SUBGROUPS + gl_SubgroupID) * 6u + c] = 0.0;
    m += subgroupAdd(keep ? 1u : 0u);
  }
  subgroupMemoryBarrierShared();
  subgroupBarrier();
  return m;
}

void main() {
  uint item = gl_WorkGroupID.z;
  uint lane = gl_LocalInvocationID.x;
  g_lanes = subgroupAdd(1u);
  g_rank = subgroupExclusiveAdd(1u);
  uint tile = gl_WorkGroupID.y * P.tiles_x + gl_WorkGroupID.x;
  uint info = 2u * (item * tile_count_total() + tile);
  uint count = tile_info[info];
  uint offset = tile_info[info + 1u];
  if (offset + count > P.bin_capacity) count = 0u;  // never (bin_scan empties overflows)
  uint bin_base = item * P.bin_capacity + offset;
  ItemDesc it = items[item];

  int px = int(gl_WorkGroupID.x) * TILE + int((lane & 7u) | (((lane >> 3u) & 1u) << 3u));
  int py0 = int(gl_WorkGroupID.y) * TILE + int(lane >> 4u) * int(PIX);
  // The pixels of this lane's subgroup (list_faces leaves out the faces that miss them).
  ivec4 block = ivec4(subgroupMin(px), subgroupMin(py0), subgroupMax(px),
                      subgroupMax(py0) + int(PIX) - 1);

  float T[PIX];
  [[unroll]] for (uint k = 0u; k < PIX; ++k) T[k] = 1.0;
  for (uint start = 0u; start < count; start += 32u) {
    uint n = stage_faces(bin_base, count, start, item);
    uint m = list_faces(n, block, false);
    for (uint i = 0u; i < m; ++i) {
      FaceGeom g = staged(listed(i));
      // All PIX rows, unrolled: T stays in registers (a loop over the face's rows indexes T
      // dynamically, which lavapipe spills to memory).
      [[unroll]] for (uint k = 0u; k < PIX; ++k) {
        int py = py0 + int(k);
        vec2 p = vec2(float(px) + 0.5, float(py) + 0.5);
        float d = signed_distance2(p, g) * P.ndc_scale2;
        float D;
        float Dc;
        soft_probability(d, P.inv_sigma, D, Dc);
        T[k] *= d <= P.blur2 ? Dc : 1.0;  // (the face's rectangle holds its blur radius)
      }
    }
    barrier();
  }

  // Loss per pixel; g = dE/dS * T is what the backward needs.
  bool has_loss = P.loss != LOSS_NONE;
  float scale = it.weight / (float(P.width) * float(P.height));
  float energy = 0.0;
  float g[PIX];
  uint n_active = 0u;
  [[unroll]] for (uint k = 0u; k < PIX; ++k) {
    int py = py0 + int(k);
    g[k] = 0.0;
    if (px < int(P.width) && py < int(P.height)) {
      uint pixel = uint(py) * P.width + uint(px);
      float S = 1.0 - T[k];
      if (has_loss) {
        float dloss;
        energy += pixel_loss(S, masks[it.mask * P.width * P.height + pixel], P.loss, dloss);
        g[k] = dloss * scale * T[k];
        n_active += g[k] != 0.0 ? 1u : 0u;
      }
      if ((P.flags & FLAG_WRITE_SILHOUETTE) != 0u)
        silhouette[item * P.width * P.height + pixel] = S;
    }
  }
  s_energy[lane] = energy;
  s_active[lane] = n_active;
  barrier();
  uint total_active = 0u;
  for (uint k = 0u; k < 32u; ++k) total_active += s_active[k];
  bool backward = (P.flags & FLAG_GRADIENTS) != 0u && has_loss && total_active > 0u;
  if (lane == 0u) {
    float e = 0.0;
    for (uint k = 0u; k < 32u; ++k) e += s_energy[k];
    tile_result[info] = e;
    tile_result[info + 1u] = backward ? float(total_active) : 0.0;
  }
  if (!backward) return;  // uniform

  for (uint start = 0u; start < count; start += 32u) {
    barrier();  // the previous chunk's s_part and staged faces are consumed
    uint n = stage_faces(bin_base, count, start, item);
    uint m = list_faces(n, block, true);
    for (uint i = 0u; i < m; ++i) {
      uint j = listed(i);
      vec2 a0 = vec2(0.0);
      vec2 a1 = vec2(0.0);
      vec2 a2 = vec2(0.0);
      FaceGeom geom = staged(j);
      [[unroll]] for (uint k = 0u; k < PIX; ++k) {  // as in the forward
        int py = py0 + int(k);
        vec2 p = vec2(float(px) + 0.5, float(py) + 0.5);
        EdgeHit h = nearest_edge(p, geom);
        float d = signed_distance2(h) * P.ndc_scale2;
        float D;
        float Dc;
        soft_probability(d, P.inv_sigma, D, Dc);
        bool use = d <= P.blur2;
        // dS/dd = -D T / sigma; g holds dE/dS * T (zero for inactive pixels).
        signed_distance2_grad(h, use ? -g[k] * D * P.inv_sigma * P.ndc_scale2 : 0.0,
                              a0, a1, a2);
      }
      a0 = subgroupAdd(a0);
      a1 = subgroupAdd(a1);
      a2 = subgroupAdd(a2);
      if (subgroupElect()) {
        uint at = (j * MAX_SUBGROUPS + gl_SubgroupID) * 6u;
        s_part[at] = a0.x;
        s_part[at + 1u] = a0.y;
        s_part[at + 2u] = a1.x;
        s_part[at + 3u] = a1.y;
        s_part[at + 4u] = a2.x;
        s_part[at + 5u] = a2.y;
      }
    }
    barrier();
    if (lane < n) {
      float acc[6] = float[6](0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
      for (uint sg = 0u; sg < gl_NumSubgroups; ++sg)
        for (uint c = 0u; c < 6u; ++c) acc[c] += s_part[(lane * MAX_SUBGROUPS + sg) * 6u + c];
      uint slot = 6u * (bin_base + start + lane);
      for (uint c = 0u; c < 6u; ++c) slot_grad[slot + c] = acc[c];
    }
  }
}
