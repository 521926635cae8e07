// CPU backend of the soft silhouette renderer (see raster_cpu.hpp). Stages per item:
//   A. project vertices, set up faces (kernels: face_pixel_rect), bin faces into tiles in
//      face order and remember, per face, its bin slots in tile row-major order;
//   B. per (item, tile): forward product over the tile's faces, per-pixel loss, then the
//      backward per face over the tile's pixels, written to the face's slot;
//   C. per item: per-face sums over slots, per-vertex gather over the vertex's corners in
//      face order, chain rule through the projection, energy as a sum over tiles in order.
// Every output has one writer and a fixed summation order: results are deterministic.
#include "cpu/raster_cpu.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "cpu/kernels.hpp"

namespace hoifit::cpu {

using kernels::abi::TILE;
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

constexpr int kTilePixels = TILE * TILE;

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

template <class R>
struct Face {
  typename GeomOf<R>::type geom;  // vertices in pixels and per-face distance constants
  glm::ivec2 rmin, rmax;
};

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
  std::vector<R> tile_energy;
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
  int tiles_x = 0, tiles_y = 0;
  R ndc_scale2 = 0, blur2 = 0, blur_pixels = 0;

  explicit Impl(unsigned threads) : pool(threads) {}

  void constants(const RasterOptions& o) {
    RasterConstants c = raster_constants(scene->width, scene->height, o.sigma);
    ndc_scale2 = c.ndc_scale2;
    blur2 = c.blur2;
    blur_pixels = c.blur_pixels;
    tiles_x = int((scene->width + TILE - 1) / TILE);
    tiles_y = int((scene->height + TILE - 1) / TILE);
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
    const size_t tiles = size_t(tiles_x) * tiles_y;
    w.faces.resize(nf);
    w.face_slot_start.assign(nf + 1, 0);
    w.tile_start.assign(tiles + 1, 0);
    for (size_t f = 0; f < nf; ++f) {
      const auto& tri = model.triangles[f];
      const V3 q0 = w.projected[tri[0]], q1 = w.projected[tri[1]], q2 = w.projected[tri[2]];
      Face<R>& fc = w.faces[f];
      fc.geom = face_geom(V2(q0.x, q0.y), V2(q1.x, q1.y), V2(q2.x, q2.y));
      if (!w.finite) {
        fc.rmin = glm::ivec2(0);
        fc.rmax = glm::ivec2(-1);
      } else {
        face_pixel_rect(q0, q1, q2, ndc_scale2, blur_pixels, int(scene->width),
                        int(scene->height), fc.rmin, fc.rmax);
      }
      uint32_t count = 0;
      if (fc.rmin.x <= fc.rmax.x && fc.rmin.y <= fc.rmax.y)
        for (int ty = fc.rmin.y / TILE; ty <= fc.rmax.y / TILE; ++ty)
          for (int tx = fc.rmin.x / TILE; tx <= fc.rmax.x / TILE; ++tx) {
            ++w.tile_start[size_t(ty) * tiles_x + tx + 1];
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
        for (int ty = fc.rmin.y / TILE; ty <= fc.rmax.y / TILE; ++ty)
          for (int tx = fc.rmin.x / TILE; tx <= fc.rmax.x / TILE; ++tx) {
            const uint32_t slot = fill[size_t(ty) * tiles_x + tx]++;
            w.bin[slot] = uint32_t(f);
            w.face_slots[k++] = slot;
          }
    }
    w.slot_grad.resize(size_t(entries) * 6);
    w.tile_energy.assign(tiles, R(0));
    w.tile_pairs.assign(tiles, 0);
    w.tile_within.assign(tiles, 0);
  }

  // Stage B for one tile. The loops over a tile row's TILE pixels are written lane by lane
  // without branches (selects instead), so that gcc turns them into SIMD over the row (16
  // floats per AVX-512 register); a pixel beyond the blur radius of a face is masked out
  // of the product (its distance test is the same as the scalar loop's `continue`). Pixels
  // of a partial tile beyond the image are computed and never read.
  void raster_tile(const RasterItem& it, Work<R>& w, int tile, const RasterOptions& o,
                   uint32_t loss, float* silhouette) {
    const int tx = tile % tiles_x, ty = tile / tiles_x;
    const int x0 = tx * TILE, y0 = ty * TILE;
    const int x1 = std::min(x0 + TILE, int(scene->width)) - 1;
    const int y1 = std::min(y0 + TILE, int(scene->height)) - 1;
    const R inv_sigma = R(1) / R(o.sigma);
    const R nscale = ndc_scale2, radius2 = blur2;
    alignas(64) R T[kTilePixels];
    alignas(64) R g[kTilePixels];
    alignas(64) R px[TILE];
    for (int l = 0; l < TILE; ++l) px[l] = R(x0 + l) + R(0.5);
    std::fill(T, T + kTilePixels, R(1));
    std::fill(g, g + kTilePixels, R(0));
    const uint32_t b0 = w.tile_start[tile], b1 = w.tile_start[tile + 1];
    uint64_t pairs = 0;
    uint64_t within = 0;  // pairs within the blur radius
    for (uint32_t s = b0; s < b1; ++s) {
      const Face<R>& fc = w.faces[w.bin[s]];
      const int xa = std::max(x0, fc.rmin.x), xb = std::min(x1, fc.rmax.x);
      const int ya = std::max(y0, fc.rmin.y), yb = std::min(y1, fc.rmax.y);
      if (xa > xb || ya > yb) continue;
      pairs += uint64_t(xb - xa + 1) * (yb - ya + 1);
      const auto geom = fc.geom;
      for (int y = ya; y <= yb; ++y) {
        R* row = T + (y - y0) * TILE;
        const R py = R(y) + R(0.5);
        int count = 0;
#pragma omp simd reduction(+ : count) aligned(row, px : 64)
        for (int l = 0; l < TILE; ++l) {
          const R d = signed_distance2(V2(px[l], py), geom) * nscale;
          R D, Dc;
          soft_probability(d, inv_sigma, D, Dc);
          const bool in = !(d > radius2);
          row[l] = in ? row[l] * Dc : row[l];
          count += in ? 1 : 0;
        }
        within += uint64_t(count);
      }
    }
    const float* mask = loss != kernels::abi::LOSS_NONE ? scene->masks[it.mask].data() : nullptr;
    const R scale = R(it.weight) / (R(scene->width) * R(scene->height));
    R energy = 0;
    bool any_gradient = false;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const int k = (y - y0) * TILE + (x - x0);
        const R S = R(1) - T[k];
        if (mask) {
          R dloss;
          energy += pixel_loss(S, R(mask[size_t(y) * scene->width + x]), loss, dloss);
          g[k] = dloss * scale * T[k];
          any_gradient |= g[k] != R(0);
        }
        if (silhouette) silhouette[size_t(y) * scene->width + x] = float(S);
      }
    w.tile_energy[tile] = energy;
    w.tile_pairs[tile] = pairs;
    w.tile_within[tile] = within;
    if (!o.gradients || !mask) return;
    // Which rows have a pixel with a gradient (a row without adds nothing).
    bool row_active[TILE];
    for (int r = 0; r < TILE; ++r) {
      bool a = false;
      for (int l = 0; l < TILE; ++l) a |= g[r * TILE + l] != R(0);
      row_active[r] = a;
    }
    for (uint32_t s = b0; s < b1; ++s) {
      const Face<R>& fc = w.faces[w.bin[s]];
      // Per-lane partial sums of d/d(p0, p1, p2), summed over the lanes in order at the end.
      alignas(64) R acc[6][TILE] = {};
      const int xa = std::max(x0, fc.rmin.x), xb = std::min(x1, fc.rmax.x);
      const int ya = std::max(y0, fc.rmin.y), yb = std::min(y1, fc.rmax.y);
      const auto geom = fc.geom;
      if (any_gradient && xa <= xb)
        for (int y = ya; y <= yb; ++y) {
          if (!row_active[y - y0]) continue;
          const R* grow = g + (y - y0) * TILE;
          const R py = R(y) + R(0.5);
          for (int l = 0; l < TILE; ++l) {
            const V2 p(px[l], py);
            const auto hit = nearest_edge(p, geom);
            const R d = signed_distance2(hit) * nscale;
            R D, Dc;
            soft_probability(d, inv_sigma, D, Dc);
            // dS/dd = -D T / sigma; grow holds dE/dS * T.
            const R up = !(d > radius2) ? -grow[l] * D * inv_sigma * nscale : R(0);
            V2 g0(0), g1(0), g2(0);
            signed_distance2_grad(hit, up, g0, g1, g2);
            acc[0][l] += g0.x;
            acc[1][l] += g0.y;
            acc[2][l] += g1.x;
            acc[3][l] += g1.y;
            acc[4][l] += g2.x;
            acc[5][l] += g2.y;
          }
        }
      R* out = &w.slot_grad[size_t(s) * 6];
      for (int c = 0; c < 6; ++c) {
        R sum = 0;
        for (int l = 0; l < TILE; ++l) sum += acc[c][l];
        out[c] = sum;
      }
    }
  }
  // Stage C.
  void finish_item(const RasterItem& it, const R* vertices, Work<R>& w, const RasterOptions& o,
                   bool has_loss, R& energy, R* grad) {
    const RasterModel& model = scene->models[it.model];
    const R scale = R(it.weight) / (R(scene->width) * R(scene->height));
    R e = 0;
    for (R te : w.tile_energy) e += te;
    energy = has_loss ? e * scale : R(0);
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
  const size_t tiles = size_t(m.tiles_x) * m.tiles_y;
  m.for_chunks(items, vertices, [&](size_t first, size_t n) {
    m.pool.parallel_for(n * tiles, [&](size_t job) {
      const size_t i = job / tiles;
      float* sil = o.silhouette ? out.silhouette.data() + (first + i) * pixels : nullptr;
      m.raster_tile(items[first + i], m.work[i], int(job % tiles), o, loss, sil);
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
    vertex_floats =
        std::max(vertex_floats, (size_t(it.vertex_offset) + scene.models[it.model].vertex_count) * 3);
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
    R energy = 0;
    for (uint32_t y = 0; y < scene.height; ++y)
      for (uint32_t x = 0; x < scene.width; ++x) {
        const V2 p(R(x) + R(0.5), R(y) + R(0.5));
        R T = 1;
        for (size_t f = 0; f < valid.size(); ++f) {
          if (!valid[f]) continue;
          const auto& t = model.triangles[f];
          const R d = signed_distance2(p, face_geom(V2(q[t[0]]), V2(q[t[1]]), V2(q[t[2]]))) * m.ndc_scale2;
          if (d > m.blur2) continue;
          R D, Dc;
          soft_probability(d, inv_sigma, D, Dc);
          T *= Dc;
        }
        const R S = R(1) - T;
        out.silhouette[i * pixels + size_t(y) * scene.width + x] = float(S);
        if (loss == kernels::abi::LOSS_NONE) continue;
        R dloss;
        energy += pixel_loss(S, R(scene.masks[it.mask][size_t(y) * scene.width + x]), loss, dloss);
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
    out.energy[i] = loss == kernels::abi::LOSS_NONE ? R(0) : energy * scale;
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
  const size_t tiles = size_t(m.tiles_x) * m.tiles_y;
  HardResult out = empty_hard_result(items.size(), pixels);
  m.for_chunks(items, vertices, [&](size_t first, size_t n) {
    m.pool.parallel_for(n * tiles, [&](size_t job) {
      const size_t i = job / tiles;
      const Work<R>& w = m.work[i];
      const RasterModel& model = scene.models[items[first + i].model];
      const int tile = int(job % tiles);
      const int x0 = (tile % m.tiles_x) * TILE, y0 = (tile / m.tiles_x) * TILE;
      const int x1 = std::min(x0 + TILE, int(scene.width)) - 1;
      const int y1 = std::min(y0 + TILE, int(scene.height)) - 1;
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const V2 p(R(x) + R(0.5), R(y) + R(0.5));
          R best = std::numeric_limits<R>::infinity();
          int32_t best_face = -1;
          for (uint32_t s = w.tile_start[tile]; s < w.tile_start[tile + 1]; ++s) {
            const uint32_t f = w.bin[s];
            const Face<R>& fc = w.faces[f];
            if (!covers(p, fc.geom.v0, fc.geom.v1, fc.geom.v2)) continue;
            const auto& t = model.triangles[f];
            const R z = perspective_depth(p, fc.geom.v0, fc.geom.v1, fc.geom.v2, w.projected[t[0]].z,
                                          w.projected[t[1]].z, w.projected[t[2]].z);
            if (z < best) best = z, best_face = int32_t(f);
          }
          const size_t k = (first + i) * pixels + size_t(y) * scene.width + x;
          if (best_face >= 0) {
            out.coverage[k] = 1;
            out.face[k] = best_face;
            out.depth[k] = float(best);
          }
        }
    });
  });
  return out;
}

template class SoftRasterCpu<float>;
template class SoftRasterCpu<double>;

}  // namespace hoifit::cpu
