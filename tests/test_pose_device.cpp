// The renderer's posed path (Rasterizer::render_posed, issue 5): the backend poses each
// item's vertices from per-part affine maps and returns energies and per-part sums only.
// Checked against the host path (pose_vertices + render + pose_vjp) on both backends, CPU
// against Vulkan, bit-for-bit determinism, revolute and prismatic parts, models with several
// movable parts, and items split across submissions.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include "hoifit/error.hpp"
#include "hoifit/model.hpp"
#include "hoifit/pose.hpp"
#include "hoifit/raster.hpp"
#include "hoifit/synth_cad.hpp"
#include "raster_test_util.hpp"
#include "test_util.hpp"

namespace hoifit {
namespace {

constexpr uint32_t kMask = 32;

// A closed box of 8 corners from `lo` to `hi`, as one part.
void append_box(ArticulatedModel& model, std::array<float, 3> lo, std::array<float, 3> hi,
                const std::optional<Joint>& joint) {
  std::vector<std::array<float, 3>> p;
  for (int i = 0; i < 8; ++i)
    p.push_back({i & 1 ? hi[0] : lo[0], i & 2 ? hi[1] : lo[1], i & 4 ? hi[2] : lo[2]});
  const std::vector<std::array<uint32_t, 3>> t = {{0, 1, 3}, {0, 3, 2}, {4, 6, 7}, {4, 7, 5},
                                                  {0, 4, 5}, {0, 5, 1}, {2, 3, 7}, {2, 7, 6},
                                                  {0, 2, 6}, {0, 6, 4}, {1, 5, 7}, {1, 7, 3}};
  append_part(model, "part" + std::to_string(model.parts.size()), p, t, joint);
}

// A cabinet with a door on an oblique hinge (revolute), a drawer (prismatic) and a body.
ArticulatedModel mixed_model() {
  ArticulatedModel m;
  m.id = "mixed";
  Joint door;
  door.type = JointType::Revolute;
  door.origin = {-0.4, 0.0, 0.32};
  const double n = std::sqrt(0.05 * 0.05 + 1.0);
  door.axis = {0.05 / n, 1.0 / n, 0.0};
  door.upper = 2.0;
  Joint drawer;
  drawer.type = JointType::Prismatic;
  drawer.origin = {0, -0.3, 0.3};
  drawer.axis = {0, 0, 1};
  drawer.upper = 0.3;
  append_box(m, {-0.4f, 0.0f, 0.3f}, {0.4f, 0.45f, 0.34f}, door);
  append_box(m, {-0.35f, -0.4f, 0.05f}, {0.35f, -0.05f, 0.33f}, drawer);
  append_box(m, {-0.45f, -0.5f, -0.3f}, {0.45f, 0.5f, 0.29f}, std::nullopt);
  validate_model(m, "mixed");
  return m;
}

// The synthetic model of `category` with the most movable parts.
ArticulatedModel most_parts(std::string_view category) {
  std::vector<ArticulatedModel> all = make_category_models(category);
  std::size_t best = 0;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (all[i].movable_count() > all[best].movable_count()) best = i;
  return all[best];
}

// Random poses in front of the camera, every movable part moved within its limits.
ObjectPose random_pose(const ArticulatedModel& model, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  ObjectPose pose;
  const double a = 0.4 * u(rng), b = 0.6 * u(rng), c = 0.3 * u(rng);
  const Mat3d rx{{{1, 0, 0}, {0, std::cos(a), -std::sin(a)}, {0, std::sin(a), std::cos(a)}}};
  const Mat3d ry{{{std::cos(b), 0, std::sin(b)}, {0, 1, 0}, {-std::sin(b), 0, std::cos(b)}}};
  const Mat3d rz{{{std::cos(c), -std::sin(c), 0}, {std::sin(c), std::cos(c), 0}, {0, 0, 1}}};
  Mat3d r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) r[i][j] += rx[i][k] * ry[k][l] * rz[l][j];
  pose.r6 = rotation_6d_from_matrix(r);
  for (double& v : pose.r6) v *= 1.0 + 0.1 * u(rng);  // not orthonormal: the general case
  pose.x = {10 * u(rng), 8 * u(rng), 260 + 20 * u(rng)};
  pose.s = {90 + 20 * u(rng), 100 + 20 * u(rng), 70 + 20 * u(rng)};
  for (const Joint& j : model.joints) {
    const double t = 0.5 + 0.5 * u(rng);
    const double motion = j.lower + t * (j.upper - j.lower);
    pose.theta.push_back(j.type == JointType::Prismatic ? 100.0 * motion : motion);
  }
  return pose;
}

// Full resolution 640 x 640, masks of 32 x 32 (factor 20).
constexpr std::array<double, 4> kCamera{600, 610, 320, 330};
constexpr std::array<float, 4> kMaskK{30.0f, 30.5f, 16.0f, 16.5f};

struct Case {
  std::vector<std::shared_ptr<const ArticulatedModel>> models;
  std::shared_ptr<RasterScene> scene;
  std::vector<PosedItem> posed_items;
  std::vector<AffineMap> maps;
  std::vector<RasterItem> raster_items;  // the same items, host-posed
  std::vector<float> vertices;
  std::vector<ObjectPose> poses;

  // `per_model` random poses of every model, each against one of `masks` masks.
  Case(std::vector<ArticulatedModel> ms, uint32_t per_model, uint32_t seed) {
    std::mt19937 rng(seed);
    scene = std::make_shared<RasterScene>();
    scene->width = scene->height = kMask;
    for (int k = 0; k < 3; ++k) {
      std::vector<float> mask(kMask * kMask, 0.0f);
      for (uint32_t y = 6 + uint32_t(k); y < 26; ++y)
        for (uint32_t x = 8; x < 24 - uint32_t(k); ++x) mask[y * kMask + x] = 1.0f;
      scene->masks.push_back(mask);
    }
    for (ArticulatedModel& m : ms) {
      scene->models.push_back(posed_raster_model(m));
      models.push_back(std::make_shared<const ArticulatedModel>(std::move(m)));
    }
    for (uint32_t mi = 0; mi < models.size(); ++mi) {
      const ArticulatedModel& m = *models[mi];
      for (uint32_t j = 0; j < per_model; ++j) {
        const ObjectPose pose = random_pose(m, rng);
        const uint32_t mask = uint32_t(posed_items.size() % 3);
        const float weight = 1.0f + 0.5f * float(j);
        posed_items.push_back(PosedItem{mi, mask, uint32_t(maps.size()), weight, kMaskK});
        for (const AffineMap& a : part_affine_maps(m, pose)) maps.push_back(a);
        raster_items.push_back(
            RasterItem{mi, mask, uint32_t(vertices.size() / 3), weight, kMaskK});
        const std::vector<float> v = pose_vertices(m, pose);
        vertices.insert(vertices.end(), v.begin(), v.end());
        poses.push_back(pose);
      }
    }
  }

  const ArticulatedModel& model(std::size_t item) const { return *models[posed_items[item].model]; }

  std::vector<AffineMap> grads(const PosedResult& r, std::size_t item) const {
    std::vector<AffineMap> out;
    for (std::size_t k = 0; k < model(item).parts.size(); ++k)
      out.push_back(r.parts[posed_items[item].map_offset + k].grad);
    return out;
  }
  // The pose gradient of an item from the posed path's sums.
  std::vector<double> pose_grad(const PosedResult& r, std::size_t item) const {
    return pack_pose(pose_grad_from_maps(model(item), poses[item], grads(r, item)));
  }
  // ... and from the host path: pose_vjp of the renderer's vertex gradient.
  std::vector<double> host_pose_grad(const RasterResult& r, std::size_t item) const {
    const std::size_t at = 3 * std::size_t(raster_items[item].vertex_offset);
    return pack_pose(pose_vjp(model(item), poses[item],
                              std::span<const float>(r.grad.data() + at,
                                                     3 * model(item).vertices.size())));
  }
  std::array<double, 2> uv(const PosedResult& r, std::size_t item) const {
    std::array<double, 2> s{0, 0};
    for (std::size_t k = 0; k < model(item).parts.size(); ++k) {
      s[0] += r.parts[posed_items[item].map_offset + k].uv[0];
      s[1] += r.parts[posed_items[item].map_offset + k].uv[1];
    }
    return s;
  }
};

double relative_l2(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0, n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d += (a[i] - b[i]) * (a[i] - b[i]), n += b[i] * b[i];
  return std::sqrt(d) / std::max(std::sqrt(n), 1e-300);
}

std::vector<ArticulatedModel> test_models() {
  return {most_parts("refrigerator"), most_parts("storage_prismatic"), mixed_model()};
}

std::vector<std::unique_ptr<Rasterizer>> backends() {
  std::vector<std::unique_ptr<Rasterizer>> out;
  out.push_back(make_cpu_rasterizer(2));
  try {
    out.push_back(make_vulkan_rasterizer());
  } catch (const Error& e) {
    ADD_FAILURE() << "no Vulkan device: " << e.what();
  }
  return out;
}

TEST(PoseMaps, MapsPoseEveryVertexAndChainToPoseVjp) {
  // Host only, in double: V = A_k v + b_k is pose_vertex, and pose_grad_from_maps of the
  // exact G = sum g [v; 1]^T is pose_vjp; likewise the centre term's du JU + dv JV.
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  for (const ArticulatedModel& m : test_models()) {
    SCOPED_TRACE(m.id);
    for (int trial = 0; trial < 3; ++trial) {
      const ObjectPose pose = random_pose(m, rng);
      const std::vector<AffineMap> maps = part_affine_maps(m, pose);
      ASSERT_EQ(maps.size(), m.parts.size());
      std::vector<float> g(3 * m.vertices.size());
      for (float& x : g) x = float(n(rng));
      std::vector<AffineMap> G(m.parts.size(), AffineMap{}), JUV(m.parts.size(), AffineMap{});
      const double du = 0.3, dv = -0.7;
      for (std::size_t k = 0; k < m.parts.size(); ++k) {
        for (uint32_t v = m.parts[k].vertex_begin; v < m.parts[k].vertex_end; ++v) {
          const auto& c = m.vertices[v];
          const double h[4] = {c[0], c[1], c[2], 1.0};
          Vec3d posed{};
          for (int r = 0; r < 3; ++r)
            for (int j = 0; j < 4; ++j) posed[r] += maps[k][4 * r + j] * h[j];
          const Vec3d expected = pose_vertex(m, pose, v);
          for (int r = 0; r < 3; ++r) EXPECT_NEAR(posed[r], expected[r], 1e-9);
          const double iz = 1.0 / posed[2];
          const Vec3d dU{kCamera[0] * iz, 0, -kCamera[0] * posed[0] * iz * iz};
          const Vec3d dV{0, kCamera[1] * iz, -kCamera[1] * posed[1] * iz * iz};
          for (int r = 0; r < 3; ++r)
            for (int j = 0; j < 4; ++j) {
              G[k][4 * r + j] += g[3 * v + r] * h[j];
              JUV[k][4 * r + j] += (du * dU[r] + dv * dV[r]) * h[j];
            }
        }
      }
      const std::vector<double> a = pack_pose(pose_grad_from_maps(m, pose, G));
      const std::vector<double> b = pack_pose(pose_vjp(m, pose, g));
      EXPECT_LT(relative_l2(a, b), 1e-10);
      const std::vector<float> zero(g.size(), 0.0f);
      const PinholeCamera cam{kCamera[0], kCamera[1], kCamera[2], kCamera[3]};
      const std::vector<double> c = pack_pose(pose_grad_from_maps(m, pose, JUV));
      const std::vector<double> d = pack_pose(pose_vjp(m, pose, zero, cam, du, dv));
      EXPECT_LT(relative_l2(c, d), 1e-10);
    }
  }
}

TEST(PoseDevice, PosedPathEqualsHostPosedRenderOnBothBackends) {
  const Case cs(test_models(), 3, 11);
  const PinholeCamera cam{kCamera[0], kCamera[1], kCamera[2], kCamera[3]};
  for (auto& backend : backends()) {
    SCOPED_TRACE(backend->name());
    backend->set_scene(cs.scene);
    RasterOptions o;
    const PosedResult posed = backend->render_posed(cs.posed_items, cs.maps, kCamera, o);
    const RasterResult host = backend->render(cs.raster_items, cs.vertices, o);
    ASSERT_EQ(posed.energy.size(), cs.posed_items.size());
    double worst_energy = 0, worst_grad = 0, worst_sum = 0;
    for (std::size_t i = 0; i < cs.posed_items.size(); ++i) {
      SCOPED_TRACE("item " + std::to_string(i) + " (" + cs.model(i).id + ")");
      ASSERT_GT(host.energy[i], 0.0f);
      const double energy = std::abs(posed.energy[i] - host.energy[i]) / std::abs(host.energy[i]);
      EXPECT_LT(energy, 1e-5);
      const double grad = relative_l2(cs.pose_grad(posed, i), cs.host_pose_grad(host, i));
      EXPECT_LT(grad, 1e-4);
      // The projected sums, against the host's double-precision ones.
      std::vector<float> scratch(3 * cs.model(i).vertices.size());
      const std::array<double, 2> expected =
          pose_vertices_projected(cs.model(i), cs.poses[i], cam, scratch);
      const std::array<double, 2> got = cs.uv(posed, i);
      for (int k = 0; k < 2; ++k) {
        const double sum = std::abs(got[k] - expected[k]) / std::abs(expected[k]);
        EXPECT_LT(sum, 1e-6);
        worst_sum = std::max(worst_sum, sum);
      }
      worst_energy = std::max(worst_energy, energy);
      worst_grad = std::max(worst_grad, grad);
    }
    std::printf("%s: largest relative differences: energy %.2e, pose gradient (L2) %.2e, "
                "projected sums %.2e\n",
                backend->name().c_str(), worst_energy, worst_grad, worst_sum);
  }
}

TEST(PoseDevice, CentreSumsGradientEqualsPoseVjpOnBothBackends) {
  const Case cs(test_models(), 2, 12);
  const PinholeCamera cam{kCamera[0], kCamera[1], kCamera[2], kCamera[3]};
  const double du = 0.02, dv = -0.05;
  for (auto& backend : backends()) {
    SCOPED_TRACE(backend->name());
    backend->set_scene(cs.scene);
    RasterOptions o;
    o.gradients = false;
    const PosedResult posed = backend->render_posed(cs.posed_items, cs.maps, kCamera, o);
    for (std::size_t i = 0; i < cs.posed_items.size(); ++i) {
      SCOPED_TRACE("item " + std::to_string(i));
      std::vector<AffineMap> g;
      for (std::size_t k = 0; k < cs.model(i).parts.size(); ++k) {
        const PartSums& s = posed.parts[cs.posed_items[i].map_offset + k];
        for (double v : s.grad) EXPECT_EQ(v, 0.0);  // no gradients asked
        AffineMap m{};
        for (int j = 0; j < 12; ++j) m[j] = du * s.du[j] + dv * s.dv[j];
        g.push_back(m);
      }
      const std::vector<float> zero(3 * cs.model(i).vertices.size(), 0.0f);
      const std::vector<double> expected =
          pack_pose(pose_vjp(cs.model(i), cs.poses[i], zero, cam, du, dv));
      EXPECT_LT(relative_l2(pack_pose(pose_grad_from_maps(cs.model(i), cs.poses[i], g)), expected),
                1e-4);
    }
  }
}

TEST(PoseDevice, CpuAndVulkanAgree) {
  const Case cs(test_models(), 3, 13);
  auto cpu = make_cpu_rasterizer(2);
  const std::unique_ptr<Rasterizer> vulkan = test::vulkan_rasterizer();  // none: fails
  cpu->set_scene(cs.scene);
  vulkan->set_scene(cs.scene);
  RasterOptions o;
  const PosedResult a = cpu->render_posed(cs.posed_items, cs.maps, kCamera, o);
  const PosedResult b = vulkan->render_posed(cs.posed_items, cs.maps, kCamera, o);
  for (std::size_t i = 0; i < cs.posed_items.size(); ++i) {
    SCOPED_TRACE("item " + std::to_string(i));
    EXPECT_NEAR(a.energy[i], b.energy[i], 1e-5 * std::abs(a.energy[i]));
    EXPECT_LT(relative_l2(cs.pose_grad(b, i), cs.pose_grad(a, i)), 1e-4);
    const auto ua = cs.uv(a, i), ub = cs.uv(b, i);
    for (int k = 0; k < 2; ++k) EXPECT_NEAR(ub[k], ua[k], 1e-6 * std::abs(ua[k]));
  }
}

void expect_bit_identical(const PosedResult& a, const PosedResult& b) {
  ASSERT_EQ(a.energy.size(), b.energy.size());
  ASSERT_EQ(a.parts.size(), b.parts.size());
  for (std::size_t i = 0; i < a.energy.size(); ++i)
    EXPECT_EQ(std::bit_cast<uint32_t>(a.energy[i]), std::bit_cast<uint32_t>(b.energy[i]))
        << "item " << i;
  for (std::size_t k = 0; k < a.parts.size(); ++k) {
    for (int j = 0; j < 12; ++j) {
      EXPECT_EQ(std::bit_cast<uint64_t>(a.parts[k].grad[j]),
                std::bit_cast<uint64_t>(b.parts[k].grad[j]));
      EXPECT_EQ(std::bit_cast<uint64_t>(a.parts[k].du[j]),
                std::bit_cast<uint64_t>(b.parts[k].du[j]));
      EXPECT_EQ(std::bit_cast<uint64_t>(a.parts[k].dv[j]),
                std::bit_cast<uint64_t>(b.parts[k].dv[j]));
    }
    for (int j = 0; j < 2; ++j)
      EXPECT_EQ(std::bit_cast<uint64_t>(a.parts[k].uv[j]),
                std::bit_cast<uint64_t>(b.parts[k].uv[j]));
  }
}

TEST(PoseDevice, TwoCallsAreBitIdentical) {
  const Case cs(test_models(), 2, 14);
  for (auto& backend : backends()) {
    SCOPED_TRACE(backend->name());
    backend->set_scene(cs.scene);
    RasterOptions o;
    const PosedResult a = backend->render_posed(cs.posed_items, cs.maps, kCamera, o);
    const PosedResult b = backend->render_posed(cs.posed_items, cs.maps, kCamera, o);
    expect_bit_identical(a, b);
  }
}

TEST(PoseDevice, SplitAcrossSubmissionsGivesTheSameBits) {
  const Case cs(test_models(), 3, 15);  // 9 items
  const std::unique_ptr<Rasterizer> vulkan = test::vulkan_rasterizer();  // none: fails
  vulkan->set_scene(cs.scene);
  RasterOptions whole;
  const PosedResult a = vulkan->render_posed(cs.posed_items, cs.maps, kCamera, whole);
  RasterOptions split;
  split.max_items_per_submission = 4;
  const PosedResult b = vulkan->render_posed(cs.posed_items, cs.maps, kCamera, split);
  EXPECT_EQ(a.submissions, 1u);
  EXPECT_EQ(b.submissions, 3u);
  expect_bit_identical(a, b);
  // The CPU path renders its items a chunk at a time (its memory bound) alike.
  const std::unique_ptr<Rasterizer> cpu = make_cpu_rasterizer(2);
  cpu->set_scene(cs.scene);
  const PosedResult c = cpu->render_posed(cs.posed_items, cs.maps, kCamera, whole);
  const PosedResult d = cpu->render_posed(cs.posed_items, cs.maps, kCamera, split);
  EXPECT_EQ(c.submissions, 1u);
  EXPECT_EQ(d.submissions, 3u);
  expect_bit_identical(c, d);
}

TEST(PoseDevice, NonFiniteMapsPoisonOnlyTheirItem) {
  Case cs(test_models(), 1, 16);
  cs.maps[cs.posed_items[1].map_offset][3] = std::numeric_limits<double>::quiet_NaN();
  for (auto& backend : backends()) {
    SCOPED_TRACE(backend->name());
    backend->set_scene(cs.scene);
    const PosedResult r = backend->render_posed(cs.posed_items, cs.maps, kCamera, RasterOptions{});
    EXPECT_TRUE(std::isfinite(r.energy[0]));
    EXPECT_TRUE(std::isnan(r.energy[1]));
    EXPECT_TRUE(std::isfinite(r.energy[2]));
    EXPECT_TRUE(std::isnan(r.parts[cs.posed_items[1].map_offset].grad[0]));
    EXPECT_TRUE(std::isfinite(r.parts[cs.posed_items[2].map_offset].grad[0]));
  }
}

// On both backends (each runs validate_posed_call and validate_raster_scene itself): BadInput
// naming the item, the model or the maps and what is wrong.
TEST(PoseDevice, CallsWithoutPosingDataAreBadInput) {
  const Case cs(test_models(), 1, 17);
  ASSERT_EQ(cs.posed_items[0].model, 0u);
  auto bare = std::make_shared<RasterScene>(*cs.scene);
  bare->models[0].rest.clear();
  bare->models[0].part_end.clear();
  std::vector<AffineMap> short_maps(cs.maps.begin(), cs.maps.end() - 1);
  const std::string last = "item " + std::to_string(cs.posed_items.size() - 1);
  const std::string past = "past the " + std::to_string(short_maps.size()) + " given";
  auto broken = std::make_shared<RasterScene>(*cs.scene);
  broken->models[0].part_end.back() -= 1;  // parts no longer cover the vertices
  const std::string ends = "its parts end at vertex " +
                           std::to_string(broken->models[0].part_end.back()) + ", not at " +
                           std::to_string(broken->models[0].vertex_count);
  for (auto& backend : backends()) {
    SCOPED_TRACE(backend->name());
    backend->set_scene(bare);
    EXPECT_TRUE(test::throws_bad_input_with(
        [&] { backend->render_posed(cs.posed_items, cs.maps, kCamera, RasterOptions{}); },
        {"item 0", "model 0", "no rest vertices and parts to pose"}));
    backend->set_scene(cs.scene);
    EXPECT_TRUE(test::throws_bad_input_with(
        [&] { backend->render_posed(cs.posed_items, short_maps, kCamera, RasterOptions{}); },
        {std::string_view(last), "maps", std::string_view(past)}));
    // Two items on the same maps (their per-part sums would overwrite each other).
    std::vector<PosedItem> shared = cs.posed_items;
    ASSERT_GE(shared.size(), 2u);
    shared[1].map_offset = shared[0].map_offset;
    EXPECT_TRUE(test::throws_bad_input_with(
        [&] { backend->render_posed(shared, cs.maps, kCamera, RasterOptions{}); },
        {"items 0 and 1 share maps", "their gradients are written, not added"}));
    std::array<double, 4> bad_camera = kCamera;
    bad_camera[2] = std::numeric_limits<double>::infinity();
    EXPECT_TRUE(test::throws_bad_input_with(
        [&] { backend->render_posed(cs.posed_items, cs.maps, bad_camera, RasterOptions{}); },
        {"non-finite sum camera"}));
    EXPECT_TRUE(test::throws_bad_input_with([&] { backend->set_scene(broken); },
                                            {"model 0", std::string_view(ends)}));
  }
}

}  // namespace
}  // namespace hoifit
