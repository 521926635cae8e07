// CPU backend paths the other renderer tests reach little or not at all: the testbed mesh
// (2520 faces) at 64x64, where faces are about a pixel wide and a band holds thousands of
// short runs (and, with that many pairs, lanes whose distance falls at the blur cut, which
// the kernels' own distance decides), and a sharp sigma at which interior pixels saturate
// (exp(-d / sigma) overflows, T = 0 exactly). Binned against brute force in double, float
// against double.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "cpu/raster_cpu.hpp"
#include "hoifit/raster.hpp"
#include "hoifit/raster_testbed.hpp"
#include "raster_test_util.hpp"

namespace hoifit::test {
namespace {

void expect_binned_equals_brute_force(const RasterTestbed& tb, float sigma, size_t* saturated) {
  const std::vector<double> v(tb.vertices.begin(), tb.vertices.end());
  cpu::SoftRasterCpu<double> d(2);
  d.set_scene(tb.scene);
  RasterOptions o;
  o.sigma = sigma;
  o.silhouette = true;
  const auto binned = d.render(tb.items, v.data(), v.size(), o);
  const auto brute = d.render_brute_force(tb.items, v.data(), o);
  EXPECT_LE(max_abs_diff(binned.silhouette, brute.silhouette), 1e-6);
  EXPECT_LE(relative_l2(binned.grad, brute.grad), 1e-6);
  for (size_t i = 0; i < tb.items.size(); ++i)
    EXPECT_NEAR(binned.energy[i], brute.energy[i], 1e-6 * std::abs(brute.energy[i])) << i;
  *saturated = size_t(std::count(brute.silhouette.begin(), brute.silhouette.end(), 1.0f));
}

TEST(RasterCpuBands, TestbedAt64EqualsBruteForce) {
  const RasterTestbed tb = make_raster_testbed(2, 5, 64, 64, 2);
  size_t saturated = 0;
  expect_binned_equals_brute_force(tb, 1e-4f, &saturated);
}

TEST(RasterCpuBands, SaturatedInteriorEqualsBruteForceAndFloatMatchesDouble) {
  const RasterTestbed tb = make_raster_testbed(2, 5, 64, 64, 2);
  const float sigma = 1e-5f;  // a pixel inside a face by one pixel: d / sigma ~ 100
  size_t saturated = 0;
  expect_binned_equals_brute_force(tb, sigma, &saturated);
  EXPECT_GT(saturated, size_t(100)) << "the case must have pixels with S = 1 exactly";

  RasterOptions o;
  o.sigma = sigma;
  o.silhouette = true;
  const std::vector<double> vd(tb.vertices.begin(), tb.vertices.end());
  cpu::SoftRasterCpu<double> d(2);
  cpu::SoftRasterCpu<float> f(2);
  d.set_scene(tb.scene);
  f.set_scene(tb.scene);
  const auto rd = d.render(tb.items, vd.data(), vd.size(), o);
  const auto rf = f.render(tb.items, tb.vertices.data(), tb.vertices.size(), o);
  EXPECT_LE(max_abs_diff(rf.silhouette, rd.silhouette), 1e-4);
  EXPECT_LT(relative_l2(rf.grad, rd.grad), 1e-3);
  for (size_t i = 0; i < tb.items.size(); ++i) {
    EXPECT_TRUE(std::isfinite(rf.energy[i])) << i;
    EXPECT_NEAR(rf.energy[i], rd.energy[i], 1e-5 * std::abs(rd.energy[i])) << i;
  }
  for (float g : rf.grad) ASSERT_TRUE(std::isfinite(g));
}

}  // namespace
}  // namespace hoifit::test
