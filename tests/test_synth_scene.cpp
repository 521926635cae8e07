// Synthetic videos (synth.hpp): the readers load them without a problem, the masks agree
// with 3d_info.txt + jointstate.txt, the person faces the object and holds the contact
// vertex, and the same seed gives the same bytes.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <cmath>
#include <filesystem>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "hoifit/cad.hpp"
#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/model.hpp"
#include "hoifit/pose.hpp"
#include "hoifit/raster.hpp"
#include "hoifit/synth.hpp"
#include "hoifit/synth_cad.hpp"
#include "hoifit/synth_person.hpp"
#include "hoifit/video.hpp"

namespace fs = std::filesystem;

namespace hoifit::test {
namespace {

constexpr double kPi = std::numbers::pi;

fs::path make_temp_dir() {
  std::string pattern = (fs::temp_directory_path() / "hoifit_synthscene_XXXXXX").string();
  if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  return pattern;
}

SynthOptions small_options(SynthPreset preset, uint64_t seed) {
  SynthOptions options;
  options.preset = preset;
  options.categories = {"refrigerator", "storage_prismatic"};
  options.videos = 1;
  options.frames = 8;
  options.seed = seed;
  return options;
}

Mat3d euler_rotation(double pitch, double yaw, double roll) {
  const Mat3d a = rotation_about_axis({1, 0, 0}, pitch), b = rotation_about_axis({0, 1, 0}, yaw),
              c = rotation_about_axis({0, 0, 1}, roll);
  Mat3d ab{}, r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) ab[i][j] += a[i][k] * b[k][j];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[i][j] += ab[i][k] * c[k][j];
  return r;
}

Vec3d sub(const std::array<float, 3>& a, const std::array<float, 3>& b) {
  return {double(a[0]) - b[0], double(a[1]) - b[1], double(a[2]) - b[2]};
}
Vec3d cross(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double angle_deg(const Vec3d& a, const Vec3d& b) {
  const double c = dot(a, b) / std::sqrt(dot(a, a) * dot(b, b));
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / kPi;
}

// One clean and one d3d data set, written once for the whole suite.
class SynthSceneFiles : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    clean_ = new fs::path(make_temp_dir());
    noisy_ = new fs::path(make_temp_dir());
    write_synth_dataset(*clean_, small_options(SynthPreset::Clean, 7));
    write_synth_dataset(*noisy_, small_options(SynthPreset::D3d, 7));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*clean_, ec);
    fs::remove_all(*noisy_, ec);
    delete clean_;
    delete noisy_;
  }
  static std::vector<fs::path> videos(const fs::path& root) {
    std::vector<fs::path> out;
    for (const char* category : {"refrigerator", "storage_prismatic"})
      for (const auto& entry : fs::directory_iterator(root / "videos" / category))
        out.push_back(entry.path());
    std::sort(out.begin(), out.end());
    return out;
  }
  static fs::path* clean_;
  static fs::path* noisy_;
};
fs::path* SynthSceneFiles::clean_ = nullptr;
fs::path* SynthSceneFiles::noisy_ = nullptr;

TEST_F(SynthSceneFiles, RoundTripsThroughTheReaders) {
  for (const fs::path* root : {clean_, noisy_}) {
    const auto dirs = videos(*root);
    ASSERT_EQ(dirs.size(), 2u);
    for (const auto& dir : dirs) {
      const Video video = load_video(dir);
      for (const auto& p : video.problems) ADD_FAILURE() << dir << ": " << p.message;
      EXPECT_TRUE(video.usable());
      EXPECT_EQ(video.frame_count(), 8u);
      EXPECT_EQ(video.width, 1280);
      EXPECT_EQ(video.height, 720);
      EXPECT_EQ(video.mask_size, 256);
      ASSERT_TRUE(video.annotation && video.part_motion);
      EXPECT_EQ(video.part_motion->size(), 8u);
      EXPECT_GE(video.human_frame_count(), root == clean_ ? 8u : 7u);
      EXPECT_EQ(video.body.vertex_count, Mannequin().vertex_count());
      EXPECT_EQ(video.category, dir.parent_path().filename().string());
      // The CAD model it names exists.
      EXPECT_NO_THROW(read_cad_model(*root / "cad", video.category, video.annotation->cad_model_id));
    }
  }
}

TEST_F(SynthSceneFiles, MasksMatchTheAnnotation) {
  auto raster = make_cpu_rasterizer();
  for (const fs::path* root : {clean_, noisy_}) {
    for (const auto& dir : videos(*root)) {
      const Video video = load_video(dir);
      const ObjectAnnotation& a = *video.annotation;
      const ArticulatedModel model = read_cad_model(*root / "cad", video.category, a.cad_model_id);
      ASSERT_LT(a.part_id, model.movable_count());
      const Aabb box = bounding_box(model);
      ObjectPose pose;
      pose.r6 = rotation_6d_from_matrix(euler_rotation(a.pitch, a.yaw, a.roll));
      for (int i = 0; i < 3; ++i) {
        pose.x[i] = 100.0 * a.translation_m[i];
        pose.s[i] = a.dimensions_cm[i] / double(box.max[i] - box.min[i]);
      }
      const bool revolute = model.joints[a.part_id].type == JointType::Revolute;
      auto scene = std::make_shared<RasterScene>();
      scene->width = scene->height = 256;
      scene->models.push_back({uint32_t(model.vertices.size()), model.triangles});
      raster->set_scene(scene);
      RasterItem item;
      const float f = float(a.focal_x) / 5.0f;
      item.K = {f, f, 640.0f / 5.0f, (360.0f + 280.0f) / 5.0f};
      double worst = 1.0;
      for (std::size_t t = 0; t < video.frame_count(); ++t) {
        pose.theta.assign(model.movable_count(), 0.0);
        const double m = (*video.part_motion)[t];
        pose.theta[a.part_id] = revolute ? m * kPi / 180.0 : m;
        const HardResult hard = raster->render_hard({item}, pose_vertices(model, pose));
        std::size_t both = 0, either = 0;
        for (std::size_t i = 0; i < hard.coverage.size(); ++i) {
          const bool p = hard.coverage[i] != 0, g = video.masks[t][i] > 0.5f;
          both += p && g;
          either += p || g;
        }
        ASSERT_GT(either, 0u) << dir << " frame " << t << ": empty mask";
        worst = std::min(worst, double(both) / double(either));
      }
      // The d3d masks have about a pixel of boundary noise on purpose.
      EXPECT_GE(worst, root == clean_ ? 0.99 : 0.75) << dir;
      std::printf("[ info ] %s %s: worst mask IoU %.6f\n", root == clean_ ? "clean" : "d3d",
                  dir.filename().c_str(), worst);
    }
  }
}

TEST_F(SynthSceneFiles, PersonFacesTheObject) {
  for (const auto& dir : videos(*clean_)) {
    const Video video = load_video(dir);
    const ObjectAnnotation& a = *video.annotation;
    const Mat3d r = euler_rotation(a.pitch, a.yaw, a.roll);
    const Vec3d into_front{r[0][2], r[1][2], r[2][2]};  // R * (0, 0, 1)
    double worst = 0;
    for (std::size_t t = 0; t < video.frame_count(); ++t) {
      ASSERT_TRUE(video.humans[t]);
      const auto& j = video.humans[t]->joints;
      Vec3d n = cross(sub(j[33], j[28]), sub(j[34], j[27]));
      if (dot(n, sub(j[31], j[33])) < 0) n = {-n[0], -n[1], -n[2]};
      worst = std::max(worst, angle_deg(n, into_front));
    }
    EXPECT_LT(worst, 30.0) << dir;
    std::printf("[ info ] %s: worst facing angle %.2f deg\n", dir.filename().c_str(), worst);
  }
}

TEST_F(SynthSceneFiles, PalmHoldsTheContactVertexAndFacesTheObject) {
  // In memory, for every category: the posed palm vertex against the posed contact vertex,
  // and the facing normal (REFERENCE.md §2, from the reference-unit joints) against the
  // object's R * n_front, on every interaction frame. A person reaching for a low handle
  // leans forward (up to 35 degrees, synth_person.hpp), which tilts the torso's normal
  // down by as much, so the bound is on the heading: both directions projected onto the
  // floor plane (perpendicular to the object's up, R * (0, -1, 0)); the 3D angle is printed.
  const Mannequin mannequin;
  for (const std::string& category : synth_categories()) {
    const auto models = make_category_models(category);
    SynthOptions options = small_options(SynthPreset::Clean, 11);
    options.frames = 12;
    for (uint32_t v = 0; v < 3; ++v) {
      const SynthScene scene = make_synth_scene(models, category, v, options);
      const ArticulatedModel& model = models[scene.model_index];
      const Mat3d r = rotation_from_6d(scene.pose.r6);
      const Vec3d into_front{r[0][2], r[1][2], r[2][2]};
      const Vec3d up{-r[0][1], -r[1][1], -r[2][1]};
      auto level = [&up](const Vec3d& w) {
        const double k = dot(w, up);
        return Vec3d{w[0] - k * up[0], w[1] - k * up[1], w[2] - k * up[2]};
      };
      double worst = 0, worst_facing = 0, worst_heading = 0;
      std::size_t held = 0;
      for (std::size_t t = 0; t < scene.motion.size(); ++t) {
        if (!scene.interacting[t]) continue;
        ++held;
        const PersonFrame person = mannequin.pose(synth_person_pose(model, scene, t));
        const auto j = to_reference_units(person, scene.height_cm).joints;
        Vec3d n = cross(sub(j[33], j[28]), sub(j[34], j[27]));
        if (dot(n, sub(j[31], j[33])) < 0) n = {-n[0], -n[1], -n[2]};
        worst_facing = std::max(worst_facing, angle_deg(n, into_front));
        worst_heading = std::max(worst_heading, angle_deg(level(n), level(into_front)));
        const auto& palm = person.vertices[mannequin.palm_vertex(scene.hand)];
        const Vec3d c = pose_vertex(model, synth_object_pose(model, scene, t), scene.contact_vertex);
        const Vec3d d{palm[0] - c[0], palm[1] - c[1], palm[2] - c[2]};
        worst = std::max(worst, std::sqrt(dot(d, d)));
      }
      EXPECT_GT(held, 0u);
      EXPECT_LT(worst, 1.0) << scene.video_name;
      EXPECT_LT(worst_heading, 30.0) << scene.video_name;
      const double opened = scene.motion.empty() ? 0 : *std::max_element(scene.motion.begin(), scene.motion.end());
      std::printf(
          "[ info ] %s %s: palm %.3f cm, heading %.1f deg, facing 3D %.1f deg over %zu frames "
          "(open %.1f %s)\n",
          category.c_str(), scene.video_name.c_str(), worst, worst_heading, worst_facing, held,
                  model.joints[scene.part].type == JointType::Revolute ? opened * 180 / kPi : opened,
                  model.joints[scene.part].type == JointType::Revolute ? "deg" : "cm");
    }
  }
}

TEST_F(SynthSceneFiles, SameSeedSameBytes) {
  const fs::path again = make_temp_dir();
  write_synth_dataset(again, small_options(SynthPreset::D3d, 7));
  std::size_t files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(*noisy_)) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), *noisy_);
    ASSERT_TRUE(fs::exists(again / rel)) << rel;
    EXPECT_EQ(read_file(entry.path()), read_file(again / rel)) << rel;
    ++files;
  }
  std::size_t again_files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(again))
    again_files += entry.is_regular_file();
  EXPECT_EQ(files, again_files);
  // Another seed gives another scene.
  const auto models = make_category_models("refrigerator");
  const auto a = make_synth_scene(models, "refrigerator", 0, small_options(SynthPreset::D3d, 7));
  const auto b = make_synth_scene(models, "refrigerator", 0, small_options(SynthPreset::D3d, 8));
  EXPECT_NE(a.focal, b.focal);
  std::error_code ec;
  fs::remove_all(again, ec);
}

TEST_F(SynthSceneFiles, UnknownCategoryIsAnError) {
  SynthOptions options;
  EXPECT_THROW(make_synth_scene(make_category_models("laptop"), "sofa", 0, options), Error);
}

// The command line: a small clean run writes the layout; bad options are exit status 2.
TEST(SynthSceneCli, WritesTheLayout) {
  const fs::path dir = make_temp_dir();
  const std::string binary = std::string("'") + HOIFIT_BINARY + "'";
  const std::string run = binary + " synth --out '" + dir.string() +
                          "' --preset clean --categories laptop --frames 4 --seed 5 >/dev/null";
  ASSERT_EQ(std::system(run.c_str()), 0);
  const fs::path video = dir / "videos" / "laptop" / "b003-0001";
  for (const char* file : {"3d_info.txt", "jointstate.txt", "body.json", "frames/0003.jpg",
                           "gt_mask/0003_object_mask.npy", "smplv2d/0003.npy",
                           "smplmesh/0003.obj", "joints3d/0003.npy"})
    EXPECT_TRUE(fs::is_regular_file(video / file)) << file;
  EXPECT_EQ(list_cad_models(dir / "cad", "laptop").size(),
            make_category_models("laptop").size());
  EXPECT_TRUE(load_video(video).usable());
  const std::string bad = binary + " synth --out '" + dir.string() + "' --preset noisy 2>/dev/null";
  const int status = std::system(bad.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace hoifit::test
