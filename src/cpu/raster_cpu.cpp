// CPU backend of the soft silhouette renderer (see raster_cpu.hpp). Stages per item:
//   A. project vertices, set up faces (kernels: face_pixel_rect), bin faces into tiles in
//      face order and remember, per face, its bin slots in tile order. The CPU's tiles are
//      bands of kBand rows across the whole width (the Vulkan backend's are TILE x TILE):
//      a face's pixels on a row are then one run, processed kLanes pixels at a time from
//      where the face starts on that row, instead of being cut at tile columns;
//   B. per (item, band): the band's chunks (each face's run of pixels on each row, in
//      pieces of kLanes), the forward product over them in face order, per-pixel loss, then
//      the backward per face over its chunks, written to the face's slot (raster_band);
//   C. per item: per-face sums over slots, per-vertex gather over the vertex's corners in
//      face order, chain rule through the projection, energy as a sum over tiles in order.
// Every output has one writer and a fixed summation order: results are deterministic.
#include "cpu/raster_cpu.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <type_traits>

#include "cpu/kernels.hpp"

namespace hoifit::cpu {

// Overload sets over float and double of the shared kernels.
using kernels::d::covers;
using kernels::d::face_pixel_rect;
using kernels::d::face_geom;
using kernels::d::face_takes_part;
using kernels::d::nearest_edge;
using kernels::d::perspective_depth;
using kernels::d::pixel_loss;
using kernels::d::project_point;
using kernels::d::projection_grad;
using kernels::d::signed_distance2;
using kernels::d::signed_distance2_grad;
using kernels::d::soft_probability;
using kernels::f::covers;
using kernels::f::face_pixel_rect;
using kernels::f::face_geom;
using kernels::f::face_takes_part;
using kernels::f::nearest_edge;
using kernels::f::perspective_depth;
using kernels::f::pixel_loss;
using kernels::f::project_point;
using kernels::f::projection_grad;
using kernels::f::signed_distance2;
using kernels::f::signed_distance2_grad;
using kernels::f::soft_probability;

namespace {

// Rows of a band, and the pixels of a row processed together (one AVX-512 register of
// floats; gcc vectorises the loops over them).
constexpr int kBand = 16;
constexpr int kLanes = 16;
static_assert(kBand <= 16, "a face's rows in a band are one SIMD pass (spans_in)");

uint32_t loss_code(LossKind loss) {
  switch (loss) {
    case LossKind::Mask: return kernels::abi::LOSS_MASK;
    case LossKind::Mse: return kernels::abi::LOSS_MSE;
    case LossKind::None: return kernels::abi::LOSS_NONE;
  }
  return kernels::abi::LOSS_NONE;
}

template <class R>
struct GeomOf;
template <>
struct GeomOf<float> {
  using type = kernels::f::FaceGeom;
};
template <>
struct GeomOf<double> {
  using type = kernels::d::FaceGeom;
};

// One edge (a, b) of a face in the form the pixel loops evaluate it along a row. With
// dx = px - a.x and dy = py - a.y (the pixel centre relative to the edge's start):
//   t     = clamp(dx tx + dy ty, 0, 1), (tx, ty) = (b - a) / |b - a|^2 (0: zero-length edge)
//   q - p = (a.x + t abx - px, a.y + t aby - py), the nearest point of the segment minus p
//   w     = dx wx + dy wy, the edge function times the face's orientation (> 0 inside)
// These are kernels/raster_math.glsl's segment_distance2 and strictly_inside regrouped, so
// that a row's terms in dy are computed once per row and a pixel costs a few FMAs per edge.
// q - p is computed in the kernels' form (a + t (b - a)) - p rather than as t abx - dx (one
// operation fewer), which rounds differently from the Vulkan backend: an optimiser's steps
// amplify that (SearchBackends' 30-step search drifted 1.2 degrees of part motion from
// Vulkan's with t abx - dx, 0.003 with this form).
template <class R>
struct EdgeRow {
  R ax, ay, abx, aby, tx, ty, wx, wy;
};

template <class R>
struct Face {
  typename GeomOf<R>::type geom;  // vertices in pixels and per-face distance constants
  glm::ivec2 rmin, rmax;
  EdgeRow<R> edge[3];  // (v0, v1), (v1, v2), (v2, v0)
  R inv_nx[3];         // 1 / geom.nx (0 where nx is 0), for the row spans
};

// kLanes pixels of one face on one row, from column x: lanes 0..n are in the face's run
// (n may exceed kLanes - 1: the run goes on in the next chunk).
struct Chunk {
  uint32_t face;
  int y, x, n;
};

// clamp(x, 0, 1) for the pixel loops, on the bit pattern: a negative x (sign bit set) becomes
// +0, and non-negative floats order as their bits do, so min with 1 is an integer min.
// std::min/max with NaN semantics compile to compares and selects, which gcc merges with
// the products that use t into longer select chains; these are three integer operations.
template <class R>
[[gnu::always_inline]] inline R clamp01(R x) {
  using I = std::conditional_t<sizeof(R) == 4, int32_t, int64_t>;
  I b = std::bit_cast<I>(x);
  b &= ~(b >> (sizeof(I) * 8 - 1));
  return std::bit_cast<R>(std::min(b, std::bit_cast<I>(R(1))));
}

// Edge e at the pixel centre (px, py), dx = px - e.ax (see EdgeRow); rt = (py - e.ay) * e.ty
// and rw = (py - e.ay) * e.wy are the row's.
template <class R>
[[gnu::always_inline]] inline void edge_at(const EdgeRow<R>& e, R px, R py, R dx, R rt, R rw,
                                           R& t, R& qx, R& qy, R& d, R& w) {
  t = clamp01(dx * e.tx + rt);
  qx = (e.ax + t * e.abx) - px;
  qy = (e.ay + t * e.aby) - py;
  d = qx * qx + qy * qy;
  w = dx * e.wx + rw;
}

// Scratch of one item, reused across calls.
template <class R>
struct Work {
  std::vector<glm::vec<3, R>> projected;
  std::vector<Face<R>> faces;
  std::vector<uint32_t> tile_start;       // tiles + 1
  std::vector<uint32_t> bin;              // face ids, ascending within a tile
  std::vector<uint32_t> face_slot_start;  // faces + 1
  std::vector<uint32_t> face_slots;       // a face's bin slots, tile row-major
  std::vector<R> slot_grad;               // 6 per bin slot: d/d(p0, p1, p2)
  std::vector<double> tile_energy;        // summed in double whatever R (16 rows x W terms each)
  std::vector<uint64_t> tile_pairs;
  std::vector<uint64_t> tile_within;
  bool finite = true;
};

}  // namespace

template <class R>
struct SoftRasterCpu<R>::Impl {
  using V2 = glm::vec<2, R>;
  using V3 = glm::vec<3, R>;
  using V4 = glm::vec<4, R>;

  ThreadPool pool;
  std::shared_ptr<const RasterScene> scene;
  std::vector<ModelAdjacency> adjacency;
  std::vector<Work<R>> work;
  int bands = 0;
  R ndc_scale2 = 0, blur2 = 0, blur_pixels = 0;

  explicit Impl(unsigned threads) : pool(threads) {}

  void constants(const RasterOptions& o) {
    RasterConstants c = raster_constants(scene->width, scene->height, o.sigma);
    ndc_scale2 = c.ndc_scale2;
    blur2 = c.blur2;
    blur_pixels = c.blur_pixels;
    bands = int((scene->height + kBand - 1) / kBand);
  }

  static V4 intrinsics(const RasterItem& it) { return V4(it.K[0], it.K[1], it.K[2], it.K[3]); }

  // Runs fn(first, n) over the items in chunks of n, after stage A for the chunk's items (into
  // work[0..n)); chunks bound the scratch memory.
  template <class Fn>
  void for_chunks(const std::vector<RasterItem>& items, const R* vertices, Fn&& fn) {
    const size_t chunk = std::max<size_t>(64, size_t(pool.size()) * 8);
    if (work.size() < std::min(chunk, items.size())) work.resize(std::min(chunk, items.size()));
    for (size_t first = 0; first < items.size(); first += chunk) {
      const size_t n = std::min(chunk, items.size() - first);
      pool.parallel_for(n, [&](size_t i) { setup_item(items[first + i], vertices, work[i]); });
      fn(first, n);
    }
  }

  // Stage A.
  void setup_item(const RasterItem& it, const R* vertices, Work<R>& w) {
    const RasterModel& model = scene->models[it.model];
    const R* v = vertices + size_t(it.vertex_offset) * 3;
    const size_t nv = model.vertex_count;
    w.finite = true;
    for (size_t k = 0; k < nv * 3; ++k)
      if (!std::isfinite(v[k])) w.finite = false;
    const V4 K = intrinsics(it);
    w.projected.resize(nv);
    for (size_t k = 0; k < nv; ++k)
      w.projected[k] = project_point(V3(v[3 * k], v[3 * k + 1], v[3 * k + 2]), K);
    const size_t nf = model.triangles.size();
    const size_t tiles = size_t(bands);
    w.faces.resize(nf);
    w.face_slot_start.assign(nf + 1, 0);
    w.tile_start.assign(tiles + 1, 0);
    for (size_t f = 0; f < nf; ++f) {
      const auto& tri = model.triangles[f];
      const V3 q0 = w.projected[tri[0]], q1 = w.projected[tri[1]], q2 = w.projected[tri[2]];
      Face<R>& fc = w.faces[f];
      fc.geom = face_geom(V2(q0.x, q0.y), V2(q1.x, q1.y), V2(q2.x, q2.y));
      edge_rows(fc);
      // A face with a non-finite vertex takes no part (face_pixel_rect), as on Vulkan; the
      // others of a non-finite item are still drawn into the debug silhouette, as on Vulkan,
      // though its energy and gradient are NaN (finish_item).
      face_pixel_rect(q0, q1, q2, ndc_scale2, blur_pixels, int(scene->width), int(scene->height),
                      fc.rmin, fc.rmax);
      uint32_t count = 0;
      if (fc.rmin.x <= fc.rmax.x && fc.rmin.y <= fc.rmax.y)
        for (int b = fc.rmin.y / kBand; b <= fc.rmax.y / kBand; ++b) {
          ++w.tile_start[size_t(b) + 1];
          ++count;
        }
      w.face_slot_start[f + 1] = w.face_slot_start[f] + count;
    }
    for (size_t t = 0; t < tiles; ++t) w.tile_start[t + 1] += w.tile_start[t];
    const uint32_t entries = w.tile_start[tiles];
    w.bin.resize(entries);
    w.face_slots.resize(entries);
    std::vector<uint32_t> fill(w.tile_start.begin(), w.tile_start.end() - 1);
    for (size_t f = 0; f < nf; ++f) {
      const Face<R>& fc = w.faces[f];
      uint32_t k = w.face_slot_start[f];
      if (fc.rmin.x <= fc.rmax.x && fc.rmin.y <= fc.rmax.y)
        for (int b = fc.rmin.y / kBand; b <= fc.rmax.y / kBand; ++b) {
          const uint32_t slot = fill[size_t(b)]++;
          w.bin[slot] = uint32_t(f);
          w.face_slots[k++] = slot;
        }
    }
    w.slot_grad.resize(size_t(entries) * 6);
    w.tile_energy.assign(tiles, 0.0);
    w.tile_pairs.assign(tiles, 0);
    w.tile_within.assign(tiles, 0);
  }

  // The face's EdgeRow constants and span reciprocals, from its geometry.
  static void edge_rows(Face<R>& fc) {
    const auto& g = fc.geom;
    const V2 v[3] = {V2(g.v0), V2(g.v1), V2(g.v2)};
    const R inv_len2[3] = {g.inv_len2.x, g.inv_len2.y, g.inv_len2.z};
    const R nx[3] = {g.nx.x, g.nx.y, g.nx.z};
    for (int k = 0; k < 3; ++k) {
      const V2 a = v[k], ab = v[(k + 1) % 3] - a;
      EdgeRow<R>& e = fc.edge[k];
      e.ax = a.x;
      e.ay = a.y;
      e.abx = ab.x;
      e.aby = ab.y;
      e.tx = ab.x * inv_len2[k];
      e.ty = ab.y * inv_len2[k];
      e.wx = ab.y * g.orient;
      e.wy = -ab.x * g.orient;
      fc.inv_nx[k] = nx[k] != R(0) ? R(1) / nx[k] : R(0);
    }
  }

  // The columns of rows ya .. ya + kBand - 1 (pixel centres) whose centres can be within the
  // blur radius of the face, within [xa, xb]: [sa[k], sb[k]] for row ya + k, sa > sb when
  // none. kernels' row_span, for a band's rows at once (a SIMD lane per row), with its
  // divisions by nx as products with 1/nx: the span only culls (the exact distance test
  // decides), and blur_pixels' margin (0.02 px) covers the extra rounding.
  void spans_in(const Face<R>& fc, int ya, int xa, int xb, int* sa, int* sb) const {
    const auto& g = fc.geom;
    const R nx[3] = {g.nx.x, g.nx.y, g.nx.z}, ny[3] = {g.ny.x, g.ny.y, g.ny.z};
    const R c[3] = {g.c.x, g.c.y, g.c.z};
    const R r = blur_pixels, big = R(3.0e38);
    for (int k = 0; k < kBand; ++k) {
      const R py = R(ya + k) + R(0.5);
      // Selects rather than branches (the signs of nx vary from face to face).
      R lo = -big, hi = big;
      bool beyond = false;  // the whole row is beyond a line with nx = 0
      for (int e = 0; e < 3; ++e) {
        const R rest = ny[e] * py + c[e];
        const R bound = (r - rest) * fc.inv_nx[e];
        hi = std::min(hi, nx[e] > R(0) ? bound : big);
        lo = std::max(lo, nx[e] < R(0) ? bound : -big);
        beyond |= (nx[e] == R(0)) & (rest > r);
      }
      const R l = std::ceil(std::min(std::max(lo - R(0.5), R(xa)), R(xb + 1)));
      const R h = std::floor(std::min(std::max(hi - R(0.5), R(xa - 1)), R(xb)));
      sa[k] = int(l);
      sb[k] = beyond ? int(l) - 1 : int(h);
    }
  }

  // Stage B for one band, in three passes over the band's faces in index order:
  //  1. the chunks: each face's run of pixels on each of its rows (spans_in), cut into
  //     chunks of kLanes pixels (a flat list: the pixel loops below then run without
  //     data-dependent branches, which on this workload mispredicted about once a row);
  //  2. forward, per chunk: the signed distances, and with z = d / sigma,
  //     1 - D = 1 / (1 + exp(-z)), so the product T of the faces' 1 - D is 1 / U with
  //     U = prod (1 + exp(-z)): the band accumulates U (an exp, an add and a multiply per
  //     pair, no division) and takes T = 1 / U per pixel; where a face covers the pixel
  //     deeply, exp overflows to inf and T = 0, as it should. Then the per-pixel loss;
  //  3. backward, per face over its chunks: d/d(p0, p1, p2) from the forward's decisions
  //     and exp values, the nearest edge recomputed.
  // The loops over the lanes are branch-free (selects instead), so that gcc turns them into
  // SIMD. A lane beyond the run, or a pixel beyond the blur radius, is masked out (the same
  // distance test as a scalar loop's `continue`). The band's rows have kLanes pixels of
  // slack past the width, computed and never read.
  void raster_band(const RasterItem& it, Work<R>& w, int band, const RasterOptions& o,
                   uint32_t loss, float* silhouette) {
    const int width = int(scene->width);
    const int y0 = band * kBand;
    const int y1 = std::min(y0 + kBand, int(scene->height)) - 1;
    const int stride = (width + kLanes - 1) / kLanes * kLanes + kLanes;
    const R inv_sigma = R(1) / R(o.sigma);
    const R neg_inv_sigma = -inv_sigma;
    const R nscale = ndc_scale2, radius2 = blur2;
    // A lane whose distance is this close to the blur radius (relatively) is decided by the
    // kernels' own signed_distance2, as the Vulkan backend computes it: the row form below
    // rounds differently, and a pair on the other side of the cut changes S by ~1e-4.
    const R near = radius2 * R(1e-3);
    thread_local std::vector<R> t_buf, g_buf, e_buf;
    thread_local std::vector<Chunk> chunks;
    thread_local std::vector<uint32_t> chunk_start;
    t_buf.assign(size_t(kBand) * stride, R(1));
    g_buf.assign(size_t(kBand) * stride, R(0));
    R* T = t_buf.data();  // U during the forward, then T
    R* g = g_buf.data();
    alignas(64) R lane[kLanes];
    for (int l = 0; l < kLanes; ++l) lane[l] = R(l);
    const uint32_t b0 = w.tile_start[band], b1 = w.tile_start[band + 1];

    // 1. The chunks, grouped by face (slot) in bin order.
    chunks.clear();
    chunk_start.resize(size_t(b1 - b0) + 1);
    uint64_t pairs = 0;
    for (uint32_t s = b0; s < b1; ++s) {
      chunk_start[s - b0] = uint32_t(chunks.size());
      const uint32_t f = w.bin[s];
      const Face<R>& fc = w.faces[f];
      const int xa = fc.rmin.x, xb = fc.rmax.x;
      const int ya = std::max(y0, fc.rmin.y), yb = std::min(y1, fc.rmax.y);
      if (xa > xb || ya > yb) continue;
      pairs += uint64_t(xb - xa + 1) * (yb - ya + 1);
      alignas(64) int sa[kBand], sb[kBand];
      spans_in(fc, ya, xa, xb, sa, sb);
      for (int y = ya; y <= yb; ++y)
        for (int x = sa[y - ya]; x <= sb[y - ya]; x += kLanes)
          chunks.push_back({f, y, x, sb[y - ya] - x});
    }
    chunk_start[b1 - b0] = uint32_t(chunks.size());
    e_buf.resize(chunks.size() * kLanes);

    // 2. Forward. Per lane, the side buffer keeps e = exp(-z) for the backward, or -1 where
    // the lane is out (beyond the run or the blur radius): the backward takes the same
    // decisions and needs no second exp.
    alignas(64) int32_t within_lane[kLanes] = {};  // pairs within the blur radius, per lane
    for (size_t c = 0; c < chunks.size(); ++c) {
      const Chunk& ch = chunks[c];
      const Face<R>& fc = w.faces[ch.face];
      const R py = R(ch.y) + R(0.5), px = R(ch.x) + R(0.5);
      R* u = T + (ch.y - y0) * stride + ch.x;
      R* ec = e_buf.data() + c * kLanes;
      alignas(64) R d[kLanes];
      int any_near = 0;
      {
        const EdgeRow<R>&e0 = fc.edge[0], &e1 = fc.edge[1], &e2 = fc.edge[2];
        const R dy0 = py - e0.ay, dy1 = py - e1.ay, dy2 = py - e2.ay;
        const R rt0 = dy0 * e0.ty, rt1 = dy1 * e1.ty, rt2 = dy2 * e2.ty;
        const R rw0 = dy0 * e0.wy, rw1 = dy1 * e1.wy, rw2 = dy2 * e2.wy;
        const R bx0 = px - e0.ax, bx1 = px - e1.ax, bx2 = px - e2.ax;
        for (int l = 0; l < kLanes; ++l) {
          R t, qx, qy, d0, d1, d2, w0, w1, w2;
          const R pxl = px + lane[l];
          edge_at(e0, pxl, py, bx0 + lane[l], rt0, rw0, t, qx, qy, d0, w0);
          edge_at(e1, pxl, py, bx1 + lane[l], rt1, rw1, t, qx, qy, d1, w1);
          edge_at(e2, pxl, py, bx2 + lane[l], rt2, rw2, t, qx, qy, d2, w2);
          const R dist = std::min(d0, std::min(d1, d2));
          const bool inside = (w0 > R(0)) & (w1 > R(0)) & (w2 > R(0));
          d[l] = (inside ? -dist : dist) * nscale;
          any_near |= std::abs(d[l] - radius2) <= near ? 1 : 0;
        }
      }
      if (any_near)  // rare
        for (int l = 0; l < kLanes; ++l)
          d[l] = signed_distance2(V2(px + lane[l], py), fc.geom) * nscale;
      for (int l = 0; l < kLanes; ++l) {
        const R e = kernels::detail::exp(d[l] * neg_inv_sigma);
        const bool in = (l <= ch.n) & !(d[l] > radius2);
        u[l] = in ? u[l] * (R(1) + e) : u[l];
        ec[l] = in ? e : R(-1);
        within_lane[l] += int32_t(in);
      }
    }
    uint64_t within = 0;
    for (int l = 0; l < kLanes; ++l) within += uint64_t(within_lane[l]);
    const float* mask = loss != kernels::abi::LOSS_NONE ? scene->masks[it.mask].data() : nullptr;
    const R scale = R(it.weight) / (R(scene->width) * R(scene->height));
    double energy = 0;  // in double: a band's 16 x W float terms would lose ~1e-5 of it
    for (int y = y0; y <= y1; ++y) {
      R* trow = T + (y - y0) * stride;
      R* grow = g + (y - y0) * stride;
      for (int x = 0; x < width; ++x) trow[x] = R(1) / trow[x];
      for (int x = 0; x < width; ++x) {
        const R S = R(1) - trow[x];
        if (mask) {
          R dloss;
          energy += double(pixel_loss(S, R(mask[size_t(y) * width + x]), loss, dloss));
          grow[x] = dloss * scale * trow[x];
        }
        if (silhouette) silhouette[size_t(y) * width + x] = float(S);
      }
    }
    w.tile_energy[band] = energy;
    w.tile_pairs[band] = pairs;
    w.tile_within[band] = within;
    if (!o.gradients || !mask) return;

    // 3. Backward.
    for (uint32_t s = b0; s < b1; ++s) {
      const Face<R>& fc = w.faces[w.bin[s]];
      // Per-lane partial sums of d/d(p0, p1, p2), summed over the lanes in order at the end.
      alignas(64) R acc[6][kLanes] = {};
      const EdgeRow<R>&e0 = fc.edge[0], &e1 = fc.edge[1], &e2 = fc.edge[2];
      for (uint32_t c = chunk_start[s - b0]; c < chunk_start[s - b0 + 1]; ++c) {
        const Chunk& ch = chunks[c];
        const R* grow = g + (ch.y - y0) * stride + ch.x;
        const R* ec = e_buf.data() + size_t(c) * kLanes;
        const R py = R(ch.y) + R(0.5), px = R(ch.x) + R(0.5);
        const R dy0 = py - e0.ay, dy1 = py - e1.ay, dy2 = py - e2.ay;
        const R rt0 = dy0 * e0.ty, rt1 = dy1 * e1.ty, rt2 = dy2 * e2.ty;
        const R rw0 = dy0 * e0.wy, rw1 = dy1 * e1.wy, rw2 = dy2 * e2.wy;
        const R bx0 = px - e0.ax, bx1 = px - e1.ax, bx2 = px - e2.ax;
        for (int l = 0; l < kLanes; ++l) {
          R t0, t1, t2, qx0, qx1, qx2, qy0, qy1, qy2, d0, d1, d2, w0, w1, w2;
          const R pxl = px + lane[l];
          edge_at(e0, pxl, py, bx0 + lane[l], rt0, rw0, t0, qx0, qy0, d0, w0);
          edge_at(e1, pxl, py, bx1 + lane[l], rt1, rw1, t1, qx1, qy1, d1, w1);
          edge_at(e2, pxl, py, bx2 + lane[l], rt2, rw2, t2, qx2, qy2, d2, w2);
          // The nearest edge, ties to the lower number (kernels' nearest_edge).
          const bool c1 = d1 < d0;
          const R d01 = c1 ? d1 : d0;
          const bool c2 = d2 < d01;
          const bool inside = (w0 > R(0)) & (w1 > R(0)) & (w2 > R(0));
          // D = 1 - 1 / (1 + e), e = exp(-z) from the forward; as e / (1 + e) where D is
          // small (no cancellation), and 1 for e = inf.
          const bool in = ec[l] >= R(0);
          const R e = in ? ec[l] : R(0);
          const R r = R(1) / (R(1) + e);
          const R D = e > R(1) ? R(1) - r : e * r;
          // dS/dd = -D T / sigma; grow holds dE/dS * T. Then kernels'
          // signed_distance2_grad: r = 2 (q - p) * upstream (sign flipped inside), to the
          // nearest edge's endpoints with weights 1 - t and t.
          const R up = in ? -grow[l] * D * inv_sigma * nscale : R(0);
          const R sgn = R(2) * (inside ? -up : up);
          const R t = c2 ? t2 : (c1 ? t1 : t0);
          const R rx = (c2 ? qx2 : (c1 ? qx1 : qx0)) * sgn;
          const R ry = (c2 ? qy2 : (c1 ? qy1 : qy0)) * sgn;
          const R ta = R(1) - t;
          const R k0 = c2 ? t : (c1 ? R(0) : ta);
          const R k1 = c2 ? R(0) : (c1 ? ta : t);
          const R k2 = c2 ? ta : (c1 ? t : R(0));
          acc[0][l] += rx * k0;
          acc[1][l] += ry * k0;
          acc[2][l] += rx * k1;
          acc[3][l] += ry * k1;
          acc[4][l] += rx * k2;
          acc[5][l] += ry * k2;
        }
      }
      R* out = &w.slot_grad[size_t(s) * 6];
      for (int c = 0; c < 6; ++c) {
        R sum = 0;
        for (int l = 0; l < kLanes; ++l) sum += acc[c][l];
        out[c] = sum;
      }
    }
  }
  // Stage C.
  void finish_item(const RasterItem& it, const R* vertices, Work<R>& w, const RasterOptions& o,
                   bool has_loss, R& energy, R* grad) {
    const RasterModel& model = scene->models[it.model];
    const R scale = R(it.weight) / (R(scene->width) * R(scene->height));
    double e = 0;
    for (double te : w.tile_energy) e += te;
    energy = has_loss ? R(e) * scale : R(0);
    const size_t nv = model.vertex_count;
    if (!w.finite) {
      energy = std::numeric_limits<R>::quiet_NaN();
      if (o.gradients) std::fill(grad, grad + nv * 3, std::numeric_limits<R>::quiet_NaN());
      return;
    }
    if (!o.gradients) return;
    if (!has_loss) {
      std::fill(grad, grad + nv * 3, R(0));
      return;
    }
    const size_t nf = model.triangles.size();
    std::vector<R> face_grad(nf * 6, R(0));
    for (size_t f = 0; f < nf; ++f)
      for (uint32_t k = w.face_slot_start[f]; k < w.face_slot_start[f + 1]; ++k) {
        const R* sg = &w.slot_grad[size_t(w.face_slots[k]) * 6];
        for (int c = 0; c < 6; ++c) face_grad[f * 6 + c] += sg[c];
      }
    const ModelAdjacency& adj = adjacency[it.model];
    const R* v = vertices + size_t(it.vertex_offset) * 3;
    const V4 K = intrinsics(it);
    for (size_t i = 0; i < nv; ++i) {
      V2 g2(0);
      for (uint32_t k = adj.start[i]; k < adj.start[i + 1]; ++k) {
        const uint32_t corner = adj.corners[k];
        g2 += V2(face_grad[(corner / 3) * 6 + (corner % 3) * 2],
                 face_grad[(corner / 3) * 6 + (corner % 3) * 2 + 1]);
      }
      V3 g3(0);
      if (g2 != V2(0)) g3 = projection_grad(V3(v[3 * i], v[3 * i + 1], v[3 * i + 2]), K, g2);
      grad[3 * i] = g3.x, grad[3 * i + 1] = g3.y, grad[3 * i + 2] = g3.z;
    }
  }
};

template <class R>
SoftRasterCpu<R>::SoftRasterCpu(unsigned threads) : impl_(std::make_unique<Impl>(threads)) {}
template <class R>
SoftRasterCpu<R>::~SoftRasterCpu() = default;

template <class R>
void SoftRasterCpu<R>::set_scene(std::shared_ptr<const RasterScene> scene) {
  impl_->scene = std::move(scene);
  impl_->adjacency.clear();
  for (const auto& m : impl_->scene->models) impl_->adjacency.push_back(build_adjacency(m));
}

template <class R>
SoftOutput<R> SoftRasterCpu<R>::render(const std::vector<RasterItem>& items, const R* vertices,
                                       size_t vertex_floats, const RasterOptions& o) {
  Impl& m = *impl_;
  m.constants(o);
  const RasterScene& scene = *m.scene;
  const uint32_t loss = loss_code(o.loss);
  const bool has_loss = loss != kernels::abi::LOSS_NONE;
  SoftOutput<R> out;
  out.energy.assign(items.size(), R(0));
  if (o.gradients) out.grad.assign(vertex_floats, R(0));
  const size_t pixels = size_t(scene.width) * scene.height;
  if (o.silhouette) out.silhouette.assign(items.size() * pixels, 0.0f);
  const size_t bands = size_t(m.bands);
  m.for_chunks(items, vertices, [&](size_t first, size_t n) {
    m.pool.parallel_for(n * bands, [&](size_t job) {
      const size_t i = job / bands;
      float* sil = o.silhouette ? out.silhouette.data() + (first + i) * pixels : nullptr;
      m.raster_band(items[first + i], m.work[i], int(job % bands), o, loss, sil);
    });
    m.pool.parallel_for(n, [&](size_t i) {
      const RasterItem& it = items[first + i];
      R* grad = o.gradients ? out.grad.data() + size_t(it.vertex_offset) * 3 : nullptr;
      m.finish_item(it, vertices, m.work[i], o, has_loss, out.energy[first + i], grad);
    });
    for (size_t i = 0; i < n; ++i) {
      for (uint64_t p : m.work[i].tile_pairs) out.pairs += p;
      for (uint64_t p : m.work[i].tile_within) out.pairs_within += p;
    }
  });
  return out;
}

template <class R>
SoftOutput<R> SoftRasterCpu<R>::render_brute_force(const std::vector<RasterItem>& items,
                                                   const R* vertices, const RasterOptions& o) {
  using V2 = glm::vec<2, R>;
  using V3 = glm::vec<3, R>;
  Impl& m = *impl_;
  m.constants(o);
  const RasterScene& scene = *m.scene;
  const uint32_t loss = loss_code(o.loss);
  const R inv_sigma = R(1) / R(o.sigma);
  const size_t pixels = size_t(scene.width) * scene.height;
  SoftOutput<R> out;
  out.energy.assign(items.size(), R(0));
  size_t vertex_floats = 0;
  for (const auto& it : items)
    vertex_floats = std::max(vertex_floats,
                             (size_t(it.vertex_offset) + scene.models[it.model].vertex_count) * 3);
  out.grad.assign(vertex_floats, R(0));
  out.silhouette.assign(items.size() * pixels, 0.0f);
  for (size_t i = 0; i < items.size(); ++i) {
    const RasterItem& it = items[i];
    const RasterModel& model = scene.models[it.model];
    const R* v = vertices + size_t(it.vertex_offset) * 3;
    const auto K = Impl::intrinsics(it);
    std::vector<V3> q(model.vertex_count);
    for (size_t k = 0; k < q.size(); ++k)
      q[k] = project_point(V3(v[3 * k], v[3 * k + 1], v[3 * k + 2]), K);
    std::vector<uint8_t> valid(model.triangles.size());
    for (size_t f = 0; f < valid.size(); ++f) {
      const auto& t = model.triangles[f];
      valid[f] = face_takes_part(q[t[0]], q[t[1]], q[t[2]], m.ndc_scale2);
    }
    std::vector<V2> vgrad(model.vertex_count, V2(0));
    const R scale = R(it.weight) / R(pixels);
    double energy = 0;
    for (uint32_t y = 0; y < scene.height; ++y)
      for (uint32_t x = 0; x < scene.width; ++x) {
        const V2 p(R(x) + R(0.5), R(y) + R(0.5));
        R T = 1;
        for (size_t f = 0; f < valid.size(); ++f) {
          if (!valid[f]) continue;
          const auto& t = model.triangles[f];
          const R d =
              signed_distance2(p, face_geom(V2(q[t[0]]), V2(q[t[1]]), V2(q[t[2]]))) * m.ndc_scale2;
          if (d > m.blur2) continue;
          R D, Dc;
          soft_probability(d, inv_sigma, D, Dc);
          T *= Dc;
        }
        const R S = R(1) - T;
        out.silhouette[i * pixels + size_t(y) * scene.width + x] = float(S);
        if (loss == kernels::abi::LOSS_NONE) continue;
        R dloss;
        energy += double(
            pixel_loss(S, R(scene.masks[it.mask][size_t(y) * scene.width + x]), loss, dloss));
        const R gp = dloss * scale * T;
        if (gp == R(0)) continue;
        for (size_t f = 0; f < valid.size(); ++f) {
          if (!valid[f]) continue;
          const auto& t = model.triangles[f];
          const auto geom = face_geom(V2(q[t[0]]), V2(q[t[1]]), V2(q[t[2]]));
          const auto hit = nearest_edge(p, geom);
          const R d = signed_distance2(hit) * m.ndc_scale2;
          if (d > m.blur2) continue;
          R D, Dc;
          soft_probability(d, inv_sigma, D, Dc);
          signed_distance2_grad(hit, -gp * D * inv_sigma * m.ndc_scale2, vgrad[t[0]],
                                vgrad[t[1]], vgrad[t[2]]);
        }
      }
    out.energy[i] = loss == kernels::abi::LOSS_NONE ? R(0) : R(energy) * scale;
    for (size_t k = 0; k < vgrad.size(); ++k) {
      if (vgrad[k] == V2(0)) continue;
      const V3 g3 = projection_grad(V3(v[3 * k], v[3 * k + 1], v[3 * k + 2]), K, vgrad[k]);
      R* g = out.grad.data() + (size_t(it.vertex_offset) + k) * 3;
      g[0] = g3.x, g[1] = g3.y, g[2] = g3.z;
    }
  }
  return out;
}

template <class R>
HardResult SoftRasterCpu<R>::render_hard(const std::vector<RasterItem>& items, const R* vertices) {
  using V2 = glm::vec<2, R>;
  Impl& m = *impl_;
  RasterOptions o;
  o.sigma = 1e-4f;  // binning only: the boxes are a superset of what a centre test needs
  m.constants(o);
  const RasterScene& scene = *m.scene;
  const size_t pixels = size_t(scene.width) * scene.height;
  const size_t bands = size_t(m.bands);
  HardResult out = empty_hard_result(items.size(), pixels);
  m.for_chunks(items, vertices, [&](size_t first, size_t n) {
    m.pool.parallel_for(n * bands, [&](size_t job) {
      const size_t i = job / bands;
      const Work<R>& w = m.work[i];
      const RasterModel& model = scene.models[items[first + i].model];
      const int band = int(job % bands);
      const int y0 = band * kBand;
      const int y1 = std::min(y0 + kBand, int(scene.height)) - 1;
      std::vector<R> best(size_t(kBand) * scene.width, std::numeric_limits<R>::infinity());
      std::vector<int32_t> best_face(best.size(), -1);
      // Faces in ascending order, a strictly nearer one replaces: ties go to the lower id.
      for (uint32_t s = w.tile_start[band]; s < w.tile_start[band + 1]; ++s) {
        const uint32_t f = w.bin[s];
        const Face<R>& fc = w.faces[f];
        const auto& t = model.triangles[f];
        for (int y = std::max(y0, fc.rmin.y); y <= std::min(y1, fc.rmax.y); ++y)
          for (int x = fc.rmin.x; x <= fc.rmax.x; ++x) {
            const V2 p(R(x) + R(0.5), R(y) + R(0.5));
            if (!covers(p, fc.geom.v0, fc.geom.v1, fc.geom.v2)) continue;
            const R z =
                perspective_depth(p, fc.geom.v0, fc.geom.v1, fc.geom.v2, w.projected[t[0]].z,
                                  w.projected[t[1]].z, w.projected[t[2]].z);
            const size_t k = size_t(y - y0) * scene.width + x;
            if (z < best[k]) best[k] = z, best_face[k] = int32_t(f);
          }
      }
      for (int y = y0; y <= y1; ++y)
        for (int x = 0; x < int(scene.width); ++x) {
          const size_t b = size_t(y - y0) * scene.width + x;
          const size_t k = (first + i) * pixels + size_t(y) * scene.width + x;
          if (best_face[b] >= 0) {
            out.coverage[k] = 1;
            out.face[k] = best_face[b];
            out.depth[k] = float(best[b]);
          }
        }
    });
  });
  return out;
}

template class SoftRasterCpu<float>;
template class SoftRasterCpu<double>;

}  // namespace hoifit::cpu
