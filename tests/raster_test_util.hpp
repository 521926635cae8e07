// Helpers for the renderer tests: small scenes, an independent reference for the soft
// silhouette of one pixel, and error measures.
#pragma once
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "hoifit/raster.hpp"

namespace hoifit::test {

// A scene with one model and optional masks.
inline std::shared_ptr<RasterScene> one_model_scene(uint32_t w, uint32_t h, uint32_t vertex_count,
                                                    std::vector<std::array<uint32_t, 3>> tris) {
  auto s = std::make_shared<RasterScene>();
  s->width = w;
  s->height = h;
  RasterModel m;
  m.vertex_count = vertex_count;
  m.triangles = std::move(tris);
  s->models.push_back(std::move(m));
  return s;
}

inline std::vector<float> disc_mask(uint32_t w, uint32_t h, double cx, double cy, double r) {
  std::vector<float> m(size_t(w) * h);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      const double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
      m[size_t(y) * w + x] = dx * dx + dy * dy < r * r ? 1.0f : 0.0f;
    }
  return m;
}

// Independent reference (written apart from kernels/): signed squared distance in pixels^2
// from p to a 2D triangle, negative strictly inside.
inline double ref_signed_distance2(double px, double py, const double t[6]) {
  auto seg = [&](double ax, double ay, double bx, double by) {
    const double ex = bx - ax, ey = by - ay;
    double s = ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey);
    s = std::clamp(s, 0.0, 1.0);
    const double qx = ax + s * ex - px, qy = ay + s * ey - py;
    return qx * qx + qy * qy;
  };
  const double d = std::min({seg(t[0], t[1], t[2], t[3]), seg(t[2], t[3], t[4], t[5]),
                             seg(t[4], t[5], t[0], t[1])});
  auto cross = [&](double ax, double ay, double bx, double by) {
    return (bx - ax) * (py - ay) - (by - ay) * (px - ax);
  };
  const double c0 = cross(t[0], t[1], t[2], t[3]), c1 = cross(t[2], t[3], t[4], t[5]),
               c2 = cross(t[4], t[5], t[0], t[1]);
  const bool inside = (c0 > 0 && c1 > 0 && c2 > 0) || (c0 < 0 && c1 < 0 && c2 < 0);
  return inside ? -d : d;
}

// Reference S at one pixel centre for 2D triangles (pixels) in a W x H image.
inline double ref_silhouette(double px, double py, const std::vector<std::array<double, 6>>& tris,
                             uint32_t w, uint32_t h, double sigma) {
  const double half = 0.5 * std::min(w, h);
  const double blur2 = sigma * std::log(1.0 / 1e-4 - 1.0);
  double T = 1.0;
  for (const auto& t : tris) {
    const double d = ref_signed_distance2(px, py, t.data()) / (half * half);
    if (d > blur2) continue;
    T *= 1.0 - 1.0 / (1.0 + std::exp(d / sigma));
  }
  return 1.0 - T;
}

template <class A, class B>
double max_abs_diff(const A& a, const B& b) {
  EXPECT_EQ(a.size(), b.size());
  double m = 0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    m = std::max(m, std::abs(double(a[i]) - double(b[i])));
  return m;
}

template <class A, class B>
double relative_l2(const A& a, const B& ref) {
  EXPECT_EQ(a.size(), ref.size());
  double num = 0, den = 0;
  for (size_t i = 0; i < std::min(a.size(), ref.size()); ++i) {
    num += (double(a[i]) - double(ref[i])) * (double(a[i]) - double(ref[i]));
    den += double(ref[i]) * double(ref[i]);
  }
  return std::sqrt(num / std::max(den, 1e-300));
}

// The Vulkan renderer for tests (lavapipe under scripts/test.sh). Created per test: a
// failure to find a device fails the test (the suite is meant to run on lavapipe).
inline std::unique_ptr<Rasterizer> vulkan_rasterizer() { return make_vulkan_rasterizer(); }

}  // namespace hoifit::test
