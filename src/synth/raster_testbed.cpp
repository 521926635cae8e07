#include "hoifit/raster_testbed.hpp"

#include <cmath>
#include <random>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "hoifit/primitives.hpp"

namespace hoifit {
namespace {

// An ellipsoid (radii 1.1, 0.85, 1.0 x R) so that rotations change the silhouette.
SimpleMesh testbed_mesh(float radius) {
  SimpleMesh m = make_uv_sphere(radius, 36, 36);
  for (auto& v : m.vertices) v = {v[0] * 1.1f, v[1] * 0.85f, v[2]};
  return m;
}

std::vector<float> posed(const SimpleMesh& m, const glm::mat3& R, const glm::vec3& t) {
  std::vector<float> out;
  out.reserve(m.vertices.size() * 3);
  for (const auto& v : m.vertices) {
    const glm::vec3 p = R * glm::vec3(v[0], v[1], v[2]) + t;
    out.insert(out.end(), {p.x, p.y, p.z});
  }
  return out;
}

glm::mat3 random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<float> n(0.0f, 1.0f);
  glm::vec3 axis(n(rng), n(rng), n(rng));
  axis = glm::normalize(axis + glm::vec3(1e-6f));
  std::uniform_real_distribution<float> angle(0.0f, 6.2831853f);
  return glm::mat3(glm::rotate(glm::mat4(1.0f), angle(rng), axis));
}

}  // namespace

RasterTestbed make_raster_testbed(uint32_t batch, uint64_t seed, uint32_t width, uint32_t height,
                                  uint32_t masks) {
  std::mt19937_64 rng(seed);
  RasterTestbed tb;
  tb.scene = std::make_shared<RasterScene>();
  tb.scene->width = width;
  tb.scene->height = height;
  // Focal length and distance scale with the mask so the coverage stays about 35%.
  const float f = 300.0f * float(std::min(width, height)) / 256.0f;
  const float z = 200.0f;
  const float radius = 52.0f;
  const SimpleMesh mesh = testbed_mesh(radius);
  RasterModel model;
  model.vertex_count = uint32_t(mesh.vertices.size());
  model.triangles = mesh.triangles;
  tb.scene->models.push_back(model);
  const std::array<float, 4> K{f, f, 0.5f * width, 0.5f * height};
  std::uniform_real_distribution<float> shift(-6.0f, 6.0f);

  // Targets: hard silhouettes of random poses.
  std::vector<glm::mat3> target_R;
  std::vector<glm::vec3> target_t;
  {
    auto cpu = make_cpu_rasterizer();
    cpu->set_scene(tb.scene);
    std::vector<RasterItem> items;
    std::vector<float> vertices;
    for (uint32_t m = 0; m < masks; ++m) {
      target_R.push_back(random_rotation(rng));
      target_t.push_back(glm::vec3(shift(rng), shift(rng), z + shift(rng)));
      RasterItem it;
      it.vertex_offset = uint32_t(vertices.size() / 3);
      it.K = K;
      items.push_back(it);
      const auto v = posed(mesh, target_R.back(), target_t.back());
      vertices.insert(vertices.end(), v.begin(), v.end());
    }
    const HardResult hard = cpu->render_hard(items, vertices);
    const size_t pixels = size_t(width) * height;
    for (uint32_t m = 0; m < masks; ++m)
      tb.scene->masks.emplace_back(hard.coverage.begin() + m * pixels,
                                   hard.coverage.begin() + (m + 1) * pixels);
  }
  // Items: each a perturbation of its target's pose.
  std::normal_distribution<float> jitter(0.0f, 0.15f);
  for (uint32_t b = 0; b < batch; ++b) {
    const uint32_t m = b % masks;
    const glm::vec3 axis = glm::normalize(glm::vec3(jitter(rng), jitter(rng), jitter(rng)) +
                                          glm::vec3(1e-3f, 0.0f, 0.0f));
    const glm::mat3 R =
        glm::mat3(glm::rotate(glm::mat4(1.0f), std::abs(jitter(rng)), axis)) * target_R[m];
    const glm::vec3 t = target_t[m] + glm::vec3(shift(rng), shift(rng), shift(rng)) * 0.5f;
    RasterItem it;
    it.mask = m;
    it.vertex_offset = uint32_t(tb.vertices.size() / 3);
    it.K = K;
    tb.items.push_back(it);
    const auto v = posed(mesh, R, t);
    tb.vertices.insert(tb.vertices.end(), v.begin(), v.end());
  }
  return tb;
}

}  // namespace hoifit
