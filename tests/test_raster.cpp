// Renderer tests: analytic values, finite-difference gradients (double), binned vs brute
// force, CPU vs Vulkan parity, edge cases, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "cpu/raster_cpu.hpp"
#include "hoifit/error.hpp"
#include "hoifit/primitives.hpp"
#include "hoifit/raster.hpp"
#include "hoifit/raster_testbed.hpp"
#include "raster_test_util.hpp"
#include "test_util.hpp"

namespace hoifit::test {
namespace {

// Camera used by the small scenes: u = 100 x / z + cx with z = 100 -> u = x + cx.
constexpr float kF = 100.0f;
constexpr float kZ = 100.0f;

RasterItem item_at(uint32_t vertex_offset, uint32_t w, uint32_t h, uint32_t mask = 0) {
  RasterItem it;
  it.vertex_offset = vertex_offset;
  it.mask = mask;
  it.K = {kF, kF, 0.5f * w, 0.5f * h};
  return it;
}

// Pixel-space 2D vertex (u, v) -> camera-frame vertex at depth kZ for item_at's camera.
void push_pixel_vertex(std::vector<float>& v, double u, double vv, uint32_t w, uint32_t h) {
  v.push_back(float((u - 0.5 * w) * kZ / kF));
  v.push_back(float((vv - 0.5 * h) * kZ / kF));
  v.push_back(kZ);
}

TEST(RasterAnalytic, LargeQuadInteriorEdgeAndBeyond) {
  const uint32_t W = 64, H = 48;
  // Quad with corners at pixel coordinates (8.5, 6.5) .. (56.5, 40.5): the pixel centres of
  // column 8 lie exactly on its left edge.
  const double x0 = 8.5, y0 = 6.5, x1 = 56.5, y1 = 40.5;
  std::vector<float> v;
  push_pixel_vertex(v, x0, y0, W, H);
  push_pixel_vertex(v, x1, y0, W, H);
  push_pixel_vertex(v, x1, y1, W, H);
  push_pixel_vertex(v, x0, y1, W, H);
  auto scene = one_model_scene(W, H, 4, {{0, 1, 2}, {0, 2, 3}});
  const std::vector<std::array<double, 6>> tris = {{x0, y0, x1, y0, x1, y1},
                                                   {x0, y0, x1, y1, x0, y1}};
  for (float sigma : {1e-4f, 1e-3f}) {
    auto cpu = make_cpu_rasterizer(2);
    cpu->set_scene(scene);
    RasterOptions o;
    o.loss = LossKind::None;
    o.gradients = false;
    o.silhouette = true;
    o.sigma = sigma;
    const RasterResult r = cpu->render({item_at(0, W, H)}, v, o);
    auto S = [&](int x, int y) { return double(r.silhouette[size_t(y) * W + x]); };
    for (int y = 8; y <= 38; ++y)
      for (int x = 10; x <= 54; ++x) EXPECT_GE(S(x, y), 0.75 - 1e-6) << x << "," << y;
    // Left edge, away from the corners: 0.5 from the face whose edge it is, times what the
    // other face (whose nearest point is farther) contributes — computed independently.
    for (int y : {15, 23, 30}) {
      const double expect = ref_silhouette(8.5, y + 0.5, tris, W, H, sigma);
      EXPECT_NEAR(S(8, y), expect, 1e-6);
      EXPECT_GE(S(8, y), 0.5 - 1e-6);
    }
    // Beyond the blur radius: exactly 0.
    const double radius_px = std::sqrt(sigma * std::log(1e4 - 1.0)) * 0.5 * std::min(W, H);
    const int beyond = int(std::floor(x0 - radius_px - 1.0));
    ASSERT_GE(beyond, 0);
    for (int y = 0; y < int(H); ++y) EXPECT_EQ(S(beyond, y), 0.0);
    // Every pixel against the reference.
    for (int y = 0; y < int(H); ++y)
      for (int x = 0; x < int(W); ++x)
        ASSERT_NEAR(S(x, y), ref_silhouette(x + 0.5, y + 0.5, tris, W, H, sigma), 1e-5)
            << x << "," << y;
  }
}

TEST(RasterAnalytic, ExactValueAtKnownDistance) {
  const uint32_t W = 40, H = 40;
  const double sigma = 1e-3;
  // A triangle whose right edge is the vertical line u = 20.5 + delta; pixel (20, 20) is
  // at distance delta outside, the nearest point being on that edge.
  for (double delta : {0.25, 0.5, 1.0, 2.0}) {
    std::vector<float> v;
    push_pixel_vertex(v, 20.5 + delta, 10.0, W, H);
    push_pixel_vertex(v, 20.5 + delta, 30.0, W, H);
    push_pixel_vertex(v, 30.0, 20.0, W, H);
    auto scene = one_model_scene(W, H, 3, {{0, 1, 2}});
    auto cpu = make_cpu_rasterizer(1);
    cpu->set_scene(scene);
    RasterOptions o;
    o.loss = LossKind::None;
    o.gradients = false;
    o.silhouette = true;
    o.sigma = float(sigma);
    const RasterResult r = cpu->render({item_at(0, W, H)}, v, o);
    const double d = delta * delta / (20.0 * 20.0);  // NDC^2: pixels / (min(W,H)/2)
    const double expect = d > sigma * std::log(1e4 - 1) ? 0.0 : 1.0 / (1.0 + std::exp(d / sigma));
    EXPECT_NEAR(r.silhouette[20 * W + 20], expect, 1e-6 + 2e-6 * expect) << delta;
  }
}

// A small closed mesh (a box split into 12 triangles), rotated, in front of the camera.
struct SmallCase {
  std::shared_ptr<RasterScene> scene;
  std::vector<RasterItem> items;
  std::vector<double> vertices;
};

SmallCase small_case(uint32_t W, uint32_t H, uint32_t n_items, uint64_t seed) {
  SimpleMesh box = make_box(14.0f, 10.0f, 12.0f, 1);
  SmallCase c;
  c.scene = one_model_scene(W, H, uint32_t(box.vertices.size()), box.triangles);
  c.scene->masks.push_back(disc_mask(W, H, 0.45 * W, 0.55 * H, 0.3 * std::min(W, H)));
  c.scene->masks.push_back(disc_mask(W, H, 0.55 * W, 0.5 * H, 0.2 * std::min(W, H)));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (uint32_t i = 0; i < n_items; ++i) {
    const double a = u(rng) * 3.0, b = u(rng) * 3.0;
    RasterItem it = item_at(uint32_t(c.vertices.size() / 3), W, H, i % 2);
    it.weight = 1.0f + 0.5f * float(i);
    c.items.push_back(it);
    for (const auto& p : box.vertices) {
      // Rotate about y by a, then about x by b.
      double x = p[0] * std::cos(a) + p[2] * std::sin(a),
             z = -p[0] * std::sin(a) + p[2] * std::cos(a);
      double y = p[1] * std::cos(b) - z * std::sin(b);
      z = p[1] * std::sin(b) + z * std::cos(b);
      c.vertices.insert(c.vertices.end(), {x + u(rng), y + u(rng), z + 2.0 * kZ});
    }
  }
  return c;
}

std::vector<float> to_float(const std::vector<double>& v) { return {v.begin(), v.end()}; }

void check_gradient_fd(LossKind loss, float sigma) {
  const uint32_t W = 40, H = 32;
  SmallCase c = small_case(W, H, 2, 11);
  cpu::SoftRasterCpu<double> ref(2);
  ref.set_scene(c.scene);
  RasterOptions o;
  o.loss = loss;
  o.sigma = sigma;
  const auto base = ref.render(c.items, c.vertices.data(), c.vertices.size(), o);
  auto total = [&](const std::vector<double>& v) {
    RasterOptions fo = o;
    fo.gradients = false;
    const auto r = ref.render(c.items, v.data(), v.size(), fo);
    return r.energy[0] + r.energy[1];
  };
  std::vector<double> numeric(c.vertices.size());
  double scale = 0;
  for (size_t k = 0; k < c.vertices.size(); ++k) {
    const double h = 1e-5;
    std::vector<double> plus = c.vertices, minus = c.vertices;
    plus[k] += h;
    minus[k] -= h;
    numeric[k] = (total(plus) - total(minus)) / (2 * h);
    scale = std::max(scale, std::abs(numeric[k]));
  }
  ASSERT_GT(scale, 0.0) << "the case must have a non-zero gradient";
  for (size_t k = 0; k < numeric.size(); ++k)
    EXPECT_LE(std::abs(base.grad[k] - numeric[k]), 1e-5 * scale)
        << "coordinate " << k << ": analytic " << base.grad[k] << " numeric " << numeric[k];

  // The float path against the double one.
  cpu::SoftRasterCpu<float> flt(2);
  flt.set_scene(c.scene);
  const std::vector<float> vf = to_float(c.vertices);
  const auto f = flt.render(c.items, vf.data(), vf.size(), o);
  EXPECT_LT(relative_l2(f.grad, base.grad), 1e-3);
  for (size_t i = 0; i < c.items.size(); ++i)
    EXPECT_NEAR(f.energy[i], base.energy[i], 1e-5 * std::abs(base.energy[i]));
}

TEST(RasterGradient, MaskLossMatchesFiniteDifferences) { check_gradient_fd(LossKind::Mask, 1e-3f); }
TEST(RasterGradient, MaskLossMatchesFiniteDifferencesSharp) {
  check_gradient_fd(LossKind::Mask, 1e-4f);
}
TEST(RasterGradient, MseMatchesFiniteDifferences) { check_gradient_fd(LossKind::Mse, 1e-3f); }

// The binned render of `c` in R against the brute-force one: S within s_tol, the gradient
// within g_tol (relative L2), energies within e_tol (relative). Returns the brute force.
template <class R>
cpu::SoftOutput<R> expect_binned_equals_brute(const SmallCase& c, const std::vector<R>& v,
                                              const RasterOptions& o, double s_tol, double g_tol,
                                              double e_tol) {
  cpu::SoftRasterCpu<R> d(2);
  d.set_scene(c.scene);
  const auto binned = d.render(c.items, v.data(), v.size(), o);
  auto brute = d.render_brute_force(c.items, v.data(), o);
  EXPECT_LE(max_abs_diff(binned.silhouette, brute.silhouette), s_tol);
  EXPECT_LE(relative_l2(binned.grad, brute.grad), g_tol);
  for (size_t i = 0; i < c.items.size(); ++i)
    EXPECT_NEAR(binned.energy[i], brute.energy[i], e_tol * std::abs(brute.energy[i]));
  return brute;
}

TEST(RasterBinning, EqualsBruteForce) {
  for (uint32_t W : {37u, 64u}) {
    SmallCase c = small_case(W, 45, 4, 5);
    for (float sigma : {1e-4f, 1e-2f}) {
      RasterOptions o;
      o.sigma = sigma;
      o.silhouette = true;
      expect_binned_equals_brute(c, c.vertices, o, 1e-6, 1e-6, 1e-6);
    }
  }
}

// Faces that cross the image's border (an object cut by the frame, as in real videos) and
// faces reaching far beyond it (scaled 4x and 40x about the optical axis, half of the items
// also moved sideways by half their depth): binned = brute force, in double and in float.
TEST(RasterBinning, EqualsBruteForceAcrossTheBorder) {
  const uint32_t W = 48, H = 40;
  for (double scale : {4.0, 40.0}) {
    SCOPED_TRACE(scale);
    SmallCase c = small_case(W, H, 4, 9);
    const size_t per_item = c.vertices.size() / c.items.size();
    for (size_t k = 0; k < c.vertices.size(); k += 3) {
      const double z = c.vertices[k + 2];
      c.vertices[k] *= scale;
      c.vertices[k + 1] *= scale;
      if ((k / per_item) % 2 == 1) c.vertices[k] += 0.5 * z;
    }
    RasterOptions o;
    o.silhouette = true;
    const auto brute = expect_binned_equals_brute(c, c.vertices, o, 1e-6, 1e-6, 1e-6);
    // The faces do cross the border: some border pixel covered, and (at 4x) some not.
    std::size_t border_covered = 0, uncovered = 0;
    for (size_t i = 0; i < c.items.size(); ++i)
      for (uint32_t y = 0; y < H; ++y)
        for (uint32_t x = 0; x < W; ++x) {
          const double v = brute.silhouette[i * W * H + size_t(y) * W + x];
          if ((x == 0 || y == 0 || x == W - 1 || y == H - 1) && v > 0.5) ++border_covered;
          if (v < 0.5) ++uncovered;
        }
    EXPECT_GT(border_covered, 0u);
    if (scale == 4.0) {
      EXPECT_GT(uncovered, 0u);
    }

    expect_binned_equals_brute(c, to_float(c.vertices), o, 1e-4, 1e-3, 1e-5);
  }
}

std::vector<std::unique_ptr<Rasterizer>> both_backends() {
  std::vector<std::unique_ptr<Rasterizer>> v;
  v.push_back(make_cpu_rasterizer());
  v.push_back(vulkan_rasterizer());
  return v;
}

// The mask loss against REFERENCE.md §3's formula, computed here from the returned S and the
// target M: E = weight * mean_pixels((0.3 [S > 0] + 0.6 M + 0.1) (S - M)^2), on both backends,
// against targets of 0/1 discs and of fractional values (0, 0.25, ..., 1). The P = [S > 0]
// part is asserted to be over 10 % of the energy, so a wrong weight of it (0.3 -> 0.9 in
// kernels/raster_math.glsl's pixel_loss: over +20 %) is far outside the 1e-5 bound.
TEST(RasterAnalytic, MaskLossEqualsItsFormula) {
  const uint32_t W = 40, H = 32;
  SmallCase c = small_case(W, H, 3, 21);
  std::vector<float> graded(size_t(W) * H);
  for (uint32_t y = 0; y < H; ++y)
    for (uint32_t x = 0; x < W; ++x) graded[size_t(y) * W + x] = float((x + 2 * y) % 5) / 4.0f;
  auto scene = std::make_shared<RasterScene>(*c.scene);
  scene->masks.push_back(graded);
  for (uint32_t i = 0; i < c.items.size(); ++i) c.items[i].mask = i;
  // Boxes about 2.5x as large on screen (x and y scaled about the optical axis): their
  // silhouettes then cover much of the discs and beyond them.
  for (size_t k = 0; k < c.vertices.size(); ++k)
    if (k % 3 != 2) c.vertices[k] *= 2.5;
  const std::vector<float> v = to_float(c.vertices);
  const size_t pixels = size_t(W) * H;
  for (auto& r : both_backends()) {
    r->set_scene(scene);
    for (float sigma : {1e-4f, 1e-2f}) {
      SCOPED_TRACE(r->name() + ", sigma " + std::to_string(sigma));
      RasterOptions o;
      o.sigma = sigma;
      o.silhouette = true;
      const RasterResult res = r->render(c.items, v, o);
      ASSERT_EQ(res.silhouette.size(), c.items.size() * pixels);
      for (size_t i = 0; i < c.items.size(); ++i) {
        const std::vector<float>& M = scene->masks[c.items[i].mask];
        double total = 0, p_part = 0;
        size_t partial = 0, covered_fraction = 0;
        for (size_t k = 0; k < pixels; ++k) {
          const double S = res.silhouette[i * pixels + k], m = M[k];
          const double r2 = (S - m) * (S - m), P = S > 0 ? 1.0 : 0.0;
          total += (0.3 * P + 0.6 * m + 0.1) * r2;
          p_part += 0.3 * P * r2;
          partial += S > 0 && S < 1;
          covered_fraction += S > 0 && m > 0 && m < 1;
        }
        const double expect = c.items[i].weight * total / double(pixels);
        EXPECT_GT(partial, 0u) << "item " << i;
        if (i == 2) {
          EXPECT_GT(covered_fraction, 0u);
        }
        EXPECT_GT(p_part, 0.1 * total) << "item " << i;
        EXPECT_NEAR(res.energy[i], expect, 1e-5 * expect) << "item " << i;
      }
    }
  }
}

void expect_parity(const RasterResult& vk, const RasterResult& cpu, double grad_tol = 1e-3,
                   double energy_tol = 1e-5) {
  ASSERT_EQ(vk.energy.size(), cpu.energy.size());
  EXPECT_LE(max_abs_diff(vk.silhouette, cpu.silhouette), 1e-4);
  for (size_t i = 0; i < cpu.energy.size(); ++i)
    EXPECT_NEAR(vk.energy[i], cpu.energy[i], energy_tol * std::abs(cpu.energy[i]) + 1e-12) << i;
  EXPECT_LE(relative_l2(vk.grad, cpu.grad), grad_tol);
}

TEST(RasterParity, VulkanMatchesCpuOnTestbed) {
  const RasterTestbed tb = make_raster_testbed(32, 3);
  auto cpu = make_cpu_rasterizer();
  auto vk = vulkan_rasterizer();
  cpu->set_scene(tb.scene);
  vk->set_scene(tb.scene);
  for (LossKind loss : {LossKind::Mask, LossKind::Mse}) {
    RasterOptions o;
    o.loss = loss;
    o.silhouette = true;
    const RasterResult a = vk->render(tb.items, tb.vertices, o);
    const RasterResult b = cpu->render(tb.items, tb.vertices, o);
    expect_parity(a, b);
    // Per item too: each item's gradient on its own.
    for (size_t i = 0; i < tb.items.size(); ++i) {
      const size_t at = size_t(tb.items[i].vertex_offset) * 3,
                   n = tb.scene->models[0].vertex_count * 3;
      std::vector<float> ga(a.grad.begin() + at, a.grad.begin() + at + n);
      std::vector<float> gb(b.grad.begin() + at, b.grad.begin() + at + n);
      EXPECT_LE(relative_l2(ga, gb), 1e-3) << "item " << i;
    }
  }
}

TEST(RasterParity, HardModeAgrees) {
  const RasterTestbed tb = make_raster_testbed(4, 9);
  auto cpu = make_cpu_rasterizer();
  auto vk = vulkan_rasterizer();
  cpu->set_scene(tb.scene);
  vk->set_scene(tb.scene);
  const HardResult a = vk->render_hard(tb.items, tb.vertices);
  const HardResult b = cpu->render_hard(tb.items, tb.vertices);
  ASSERT_EQ(a.coverage.size(), b.coverage.size());
  size_t coverage_diff = 0, face_diff = 0, covered = 0;
  for (size_t k = 0; k < a.coverage.size(); ++k) {
    coverage_diff += a.coverage[k] != b.coverage[k];
    face_diff += a.face[k] != b.face[k];
    covered += b.coverage[k];
    if (a.face[k] >= 0 && a.face[k] == b.face[k]) {
      EXPECT_NEAR(a.depth[k], b.depth[k], 1e-3f);
    }
  }
  EXPECT_GT(covered, a.coverage.size() / 5);
  // Pixel centres within float rounding of an edge may fall either way.
  EXPECT_LE(coverage_diff, a.coverage.size() / 5000);
  EXPECT_LE(face_diff, a.coverage.size() / 500);
}

TEST(RasterParity, NonSquareAndTinyMasks) {
  for (auto [W, H] : {std::pair<uint32_t, uint32_t>{640, 360}, {640, 640}, {1, 1}, {17, 5}}) {
    SCOPED_TRACE(testing::Message() << W << "x" << H);
    const RasterTestbed tb = make_raster_testbed(3, 21, W, H, 2);
    auto cpu = make_cpu_rasterizer();
    auto vk = vulkan_rasterizer();
    cpu->set_scene(tb.scene);
    vk->set_scene(tb.scene);
    RasterOptions o;
    o.silhouette = true;
    // Masks of a few pixels have no average to hide rounding: each pixel's (S - M)^2, the
    // product of thousands of faces' factors (each backend's exp and FMA contraction), is
    // compared nearly directly, so they get looser bounds.
    const bool tiny = std::min(W, H) < 32;
    expect_parity(vk->render(tb.items, tb.vertices, o), cpu->render(tb.items, tb.vertices, o),
                  tiny ? 2e-3 : 1e-3, tiny ? 1e-4 : 1e-5);
  }
}

TEST(RasterEdgeCases, EmptyBatch) {
  const RasterTestbed tb = make_raster_testbed(1, 1);
  for (auto& r : both_backends()) {
    r->set_scene(tb.scene);
    RasterOptions o;
    o.silhouette = true;
    const RasterResult res = r->render({}, {}, o);
    EXPECT_TRUE(res.energy.empty());
    EXPECT_TRUE(res.grad.empty());
    EXPECT_TRUE(res.silhouette.empty());
    EXPECT_TRUE(r->render_hard({}, {}).coverage.empty());
  }
}

TEST(RasterEdgeCases, OffScreenBehindCameraAndDegenerate) {
  const uint32_t W = 32, H = 32;
  auto scene = one_model_scene(W, H, 3, {{0, 1, 2}});
  scene->masks.push_back(disc_mask(W, H, 16, 16, 8));
  // 0: far off screen; 1: crossing z = 0; 2: zero area (collinear); 3: all behind.
  std::vector<float> v = {500, 500, 100, 520, 500, 100, 500, 520, 100,   //
                          -10, -10, 50,  10,  -10, -5,  0,   10,  50,    //
                          -10, -10, 100, 0,   0,   100, 10,  10,  100,   //
                          -10, -10, -50, 10,  -10, -50, 0,   10,  -50};
  std::vector<RasterItem> items;
  for (uint32_t i = 0; i < 4; ++i) items.push_back(item_at(3 * i, W, H));
  const double empty_energy = [&] {
    double e = 0;
    for (float m : scene->masks[0]) e += (0.6 * m + 0.1) * m * m;
    return e / (W * H);
  }();
  for (auto& r : both_backends()) {
    r->set_scene(scene);
    RasterOptions o;
    o.silhouette = true;
    const RasterResult res = r->render(items, v, o);
    for (float s : res.silhouette) EXPECT_EQ(s, 0.0f);
    for (float g : res.grad) EXPECT_EQ(g, 0.0f);
    for (float e : res.energy) EXPECT_NEAR(e, empty_energy, 1e-6);
  }
}

TEST(RasterEdgeCases, NonFiniteItemIsMarkedOthersUnaffected) {
  const RasterTestbed tb = make_raster_testbed(3, 4);
  std::vector<float> v = tb.vertices;
  v[size_t(tb.items[1].vertex_offset) * 3 + 5] = std::numeric_limits<float>::quiet_NaN();
  std::vector<std::vector<float>> silhouettes;
  for (auto& r : both_backends()) {
    r->set_scene(tb.scene);
    const RasterResult clean = r->render(tb.items, tb.vertices, {});
    const RasterResult bad = r->render(tb.items, v, {});
    EXPECT_TRUE(std::isnan(bad.energy[1]));
    EXPECT_EQ(bad.energy[0], clean.energy[0]);
    EXPECT_EQ(bad.energy[2], clean.energy[2]);
    // The debug silhouette draws the item's finite faces on both backends (the CPU drew
    // none): the same picture, not empty.
    RasterOptions o;
    o.silhouette = true;
    o.gradients = false;
    silhouettes.push_back(r->render(tb.items, v, o).silhouette);
  }
  ASSERT_EQ(silhouettes.size(), 2u);
  ASSERT_EQ(silhouettes[0].size(), silhouettes[1].size());
  const std::size_t pixels = silhouettes[0].size() / tb.items.size();
  double covered = 0, worst = 0;
  for (std::size_t p = pixels; p < 2 * pixels; ++p) {
    covered += silhouettes[0][p];
    worst = std::max(worst, double(std::abs(silhouettes[0][p] - silhouettes[1][p])));
  }
  EXPECT_GT(covered, 1.0);
  EXPECT_LT(worst, 1e-4);
}

TEST(RasterEdgeCases, LargeBatchIsSplitAndBinsGrow) {
  // 1024 items of a small mesh, at most 100 items per submission.
  const uint32_t W = 24, H = 20;
  SmallCase c = small_case(W, H, 1024, 8);
  const std::vector<float> v = to_float(c.vertices);
  auto cpu = make_cpu_rasterizer();
  auto vk = vulkan_rasterizer();
  cpu->set_scene(c.scene);
  vk->set_scene(c.scene);
  RasterOptions o;
  o.max_items_per_submission = 100;
  const RasterResult a = vk->render(c.items, v, o);
  EXPECT_GE(a.submissions, 11u);
  expect_parity(a, cpu->render(c.items, v, o));

  // Bins: 600 overlapping large triangles over a 64 x 64 image (16 tiles each) need far
  // more entries than the first guess; the batch is redone, nothing is lost.
  const uint32_t N = 600;
  std::vector<std::array<uint32_t, 3>> tris;
  std::vector<float> big;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> jitter(-3, 3);
  for (uint32_t f = 0; f < N; ++f) {
    tris.push_back({3 * f, 3 * f + 1, 3 * f + 2});
    push_pixel_vertex(big, -5 + jitter(rng), -5 + jitter(rng), 64, 64);
    push_pixel_vertex(big, 70 + jitter(rng), 0 + jitter(rng), 64, 64);
    push_pixel_vertex(big, 10 + jitter(rng), 70 + jitter(rng), 64, 64);
  }
  auto scene = one_model_scene(64, 64, 3 * N, tris);
  scene->masks.push_back(disc_mask(64, 64, 30, 30, 20));
  cpu->set_scene(scene);
  auto vk2 = vulkan_rasterizer();
  vk2->set_scene(scene);
  RasterOptions so;
  so.silhouette = true;
  const RasterResult g = vk2->render({item_at(0, 64, 64)}, big, so);
  EXPECT_GE(g.bin_regrows, 1u);
  expect_parity(g, cpu->render({item_at(0, 64, 64)}, big, so));
}

// N small triangles of 16 x 16 pixels, all on one tile, jittered so no two coincide.
std::shared_ptr<RasterScene> faces_on_one_tile(uint32_t N, std::vector<float>& v) {
  std::vector<std::array<uint32_t, 3>> tris;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> j(-1.0, 1.0);
  for (uint32_t f = 0; f < N; ++f) {
    tris.push_back({3 * f, 3 * f + 1, 3 * f + 2});
    push_pixel_vertex(v, 3 + j(rng), 3 + j(rng), 16, 16);
    push_pixel_vertex(v, 13 + j(rng), 5 + j(rng), 16, 16);
    push_pixel_vertex(v, 6 + j(rng), 13 + j(rng), 16, 16);
  }
  auto scene = one_model_scene(16, 16, 3 * N, tris);
  scene->masks.push_back(disc_mask(16, 16, 8, 8, 5));
  return scene;
}

TEST(RasterEdgeCases, DenseTileMatchesCpuBelowLavapipesCap) {
  // 3300 faces on one tile: just below the faces-per-tile cap that keeps raster_soft clear of
  // llvmpipe's loop limit; a truncated loop would show here as a wrong energy or gradient.
  std::vector<float> v;
  auto scene = faces_on_one_tile(3300, v);
  auto cpu = make_cpu_rasterizer();
  auto vk = vulkan_rasterizer();
  cpu->set_scene(scene);
  vk->set_scene(scene);
  RasterOptions o;
  o.silhouette = true;
  expect_parity(vk->render({item_at(0, 16, 16)}, v, o), cpu->render({item_at(0, 16, 16)}, v, o),
                2e-3, 1e-4);
}

TEST(RasterEdgeCases, TooManyFacesOnOneTileIsRefusedOnLavapipe) {
  // 3401 faces on one tile: the CPU path renders it, lavapipe (whose lanes loop over a tile's
  // faces, past its loop cap: see raster_vk.cpp) refuses it clearly.
  std::vector<float> v;
  auto scene = faces_on_one_tile(3401, v);
  auto cpu = make_cpu_rasterizer();
  cpu->set_scene(scene);
  EXPECT_TRUE(std::isfinite(cpu->render({item_at(0, 16, 16)}, v, {}).energy[0]));
  auto vk = vulkan_rasterizer();
  if (vk->name().find("llvmpipe") == std::string::npos) GTEST_SKIP() << "not lavapipe";
  vk->set_scene(scene);
  try {
    vk->render({item_at(0, 16, 16)}, v, {});
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::BadInput);
    EXPECT_NE(std::string(e.what()).find("faces fall on one 16x16 tile"), std::string::npos);
  }
}

TEST(RasterDeterminism, BitIdenticalRuns) {
  const RasterTestbed tb = make_raster_testbed(16, 12);
  for (auto& r : both_backends()) {
    r->set_scene(tb.scene);
    RasterOptions o;
    o.silhouette = true;
    const RasterResult a = r->render(tb.items, tb.vertices, o);
    const RasterResult b = r->render(tb.items, tb.vertices, o);
    EXPECT_EQ(a.energy, b.energy) << r->name();
    EXPECT_EQ(a.grad, b.grad) << r->name();
    EXPECT_EQ(a.silhouette, b.silhouette) << r->name();
  }
}

// Each refusal is BadInput with a message naming what is wrong, on both backends (each runs
// the shared checks itself: a backend that skipped one would read past its buffers).
TEST(RasterValidation, BadScenesAndCallsAreRefused) {
  for (auto& r : both_backends()) {
    SCOPED_TRACE(r->name());
    auto scene = one_model_scene(8, 8, 3, {{0, 1, 3}});
    EXPECT_TRUE(throws_bad_input_with([&] { r->set_scene(scene); },
                                      {"model 0", "face index 3", "past its 3 vertices"}));
    scene = one_model_scene(8, 8, 3, {{0, 1, 2}});
    scene->masks.push_back(std::vector<float>(63, 0.0f));
    EXPECT_TRUE(throws_bad_input_with([&] { r->set_scene(scene); },
                                      {"mask 0", "has 63 values, expected 64"}));
    scene->masks[0].assign(64, 0.0f);
    r->set_scene(scene);
    const std::vector<float> v(9, 1.0f);
    auto refused = [&](const RasterItem& it, const std::vector<std::string_view>& parts) {
      EXPECT_TRUE(throws_bad_input_with([&] { r->render({it}, v, {}); }, parts)) << "render";
      EXPECT_TRUE(throws_bad_input_with([&] { r->render_hard({it}, v); }, parts)) << "hard";
    };
    RasterItem it = item_at(0, 8, 8);
    it.model = 1;
    refused(it, {"item 0", "model 1 not in the scene"});
    refused(item_at(1, 8, 8), {"item 0", "vertices 1..4 past the 3 given"});
    // Two items on the same vertices (their gradients would overwrite each other).
    EXPECT_TRUE(throws_bad_input_with([&] { r->render({item_at(0, 8, 8), item_at(0, 8, 8)}, v, {}); },
                                      {"items 0 and 1 share vertices 0..3", "not added"}));
    // Without gradients they may (the pictures' hard renders draw one mesh twice).
    EXPECT_NO_THROW(r->render_hard({item_at(0, 8, 8), item_at(0, 8, 8)}, v));
    it = item_at(0, 8, 8);
    it.K[0] = -1;
    refused(it, {"item 0", "focal lengths must be positive"});
    RasterOptions no_blur;
    no_blur.sigma = 0;
    EXPECT_TRUE(throws_bad_input_with([&] { r->render({item_at(0, 8, 8)}, v, no_blur); },
                                      {"sigma must be positive"}));
    auto huge = one_model_scene(100000, 100000, 3, {{0, 1, 2}});
    EXPECT_TRUE(throws_bad_input_with([&] { r->set_scene(huge); },
                                      {"mask size 100000x100000 out of range", "16384"}));
  }
}

}  // namespace
}  // namespace hoifit::test
