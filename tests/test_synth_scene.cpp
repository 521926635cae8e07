// Synthetic videos (synth.hpp): the readers load them without a problem, the masks agree
// with 3d_info.txt + jointstate.txt, the person faces the object and holds the contact
// vertex, and the same seed gives the same bytes.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "hoifit/cad.hpp"
#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/human.hpp"
#include "hoifit/model.hpp"
#include "hoifit/pose.hpp"
#include "hoifit/raster.hpp"
#include "hoifit/synth.hpp"
#include "hoifit/synth_cad.hpp"
#include "hoifit/synth_person.hpp"
#include "hoifit/video.hpp"
#include "test_util.hpp"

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
      EXPECT_NO_THROW(
          read_cad_model(*root / "cad", video.category, video.annotation->cad_model_id));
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

// Every model and movable part of every category, with three seeds, in memory: the part
// opens by 40-100 degrees or 20-40 cm within its limit; the object (every vertex) is inside
// the 1280x720 frame with a margin on every frame; the feet stay planted (the SPIN foot
// joints move less than 1 cm from frame to frame); with the clean preset the palm is on the
// contact vertex (< 1 cm) on every interaction frame and the facing normal (hoifit's
// body_facing_normal of the reference-unit joints, which joints3d holds) is within 30
// degrees of the object's R * n_front on every frame; with the d3d preset the palm is
// 3-8 cm off it.
constexpr std::array<uint32_t, 10> kFootJoints = {
    spin::kOpRightAnkle,  spin::kOpLeftAnkle,    spin::kOpLeftBigToe,
    spin::kOpLeftSmallToe, spin::kOpLeftHeel,    spin::kOpRightBigToe,
    spin::kOpRightSmallToe, spin::kOpRightHeel,  spin::kRightAnkle,
    spin::kLeftAnkle};
constexpr double kFrameMargin = 16.0;  // pixels

double distance(const std::array<float, 3>& a, const std::array<float, 3>& b) {
  const Vec3d d = sub(a, b);
  return std::sqrt(dot(d, d));
}

void check_every_part(SynthPreset preset) {
  const Mannequin mannequin;
  const bool clean = preset == SynthPreset::Clean;
  for (const std::string& category : synth_categories()) {
    const auto models = make_category_models(category);
    double lo = 1e9, hi = 0, worst_palm = 0, worst_facing = 0, worst_foot = 0, margin = 1e9;
    double off_lo = 1e9, off_hi = 0;  // d3d: the palm's distance from the contact
    std::size_t scenes = 0;
    for (uint32_t m = 0; m < models.size(); ++m) {
      const ArticulatedModel& model = models[m];
      for (uint32_t k = 0; k < model.movable_count(); ++k) {
        // Only parts of the category's joint type move (SynthSceneMotion.OnlyPartsOfThe...).
        const bool prismatic_category = category == "storage_prismatic";
        if ((model.joints[k].type == JointType::Prismatic) != prismatic_category) continue;
        for (const uint64_t seed : {1, 2, 3}) {
          SynthOptions options;
          options.preset = preset;
          options.seed = seed;
          options.model_index = m;
          options.part = k;
          const SynthScene scene = make_synth_scene(models, category, uint32_t(seed - 1), options);
          const std::string name = model.id + " part " + std::to_string(k) + " seed " +
                                   std::to_string(seed) + " " + scene.video_name;
          ASSERT_EQ(scene.model_index, m);
          ASSERT_EQ(scene.part, k);
          ++scenes;
          // The opening (the largest motion) and the limit, in degrees or cm.
          const Joint& joint = model.joints[k];
          const bool revolute = joint.type == JointType::Revolute;
          const double opening = *std::max_element(scene.motion.begin(), scene.motion.end()) *
                                 (revolute ? 180.0 / kPi : 1.0);
          const Vec3d axis{joint.axis[0] * scene.pose.s[0], joint.axis[1] * scene.pose.s[1],
                           joint.axis[2] * scene.pose.s[2]};
          const double limit =
              revolute ? joint.upper * 180.0 / kPi : joint.upper * std::sqrt(dot(axis, axis));
          EXPECT_GE(opening, revolute ? 40.0 : 20.0) << name;
          EXPECT_LE(opening, revolute ? 100.0 : 40.0) << name;
          EXPECT_LE(opening, limit) << name;
          // Within the fit's range term too, which allows 100 x a prismatic limit in cm.
          if (!revolute) {
            EXPECT_LE(opening, 100.0 * joint.upper + 1e-6) << name;
          }
          EXPECT_GE(*std::min_element(scene.motion.begin(), scene.motion.end()), 0.0) << name;
          lo = std::min(lo, opening);
          hi = std::max(hi, opening);

          const Mat3d r = rotation_from_6d(scene.pose.r6);
          const Vec3d into_front{r[0][2], r[1][2], r[2][2]};  // R * (0, 0, 1)
          double palm_error = 0, facing = 0, foot = 0, in_frame = 1e9;
          PersonFrame previous;
          for (std::size_t t = 0; t < scene.motion.size(); ++t) {
            const ObjectPose pose = synth_object_pose(model, scene, t);
            const std::vector<float> v = pose_vertices(model, pose);
            for (std::size_t i = 0; i < v.size(); i += 3) {
              const double u = scene.focal * v[i] / v[i + 2] + 640.0;
              const double w = scene.focal * v[i + 1] / v[i + 2] + 360.0;
              in_frame = std::min({in_frame, u, 1280.0 - u, w, 720.0 - w});
            }
            const PersonFrame person = mannequin.pose(synth_person_pose(model, scene, t));
            EXPECT_EQ(scene.stance_cm[t], scene.stance_cm[0]) << name << " frame " << t;
            if (t > 0)
              for (const uint32_t j : kFootJoints)
                foot = std::max(foot, distance(person.joints[j], previous.joints[j]));
            previous = person;
            if (scene.interacting[t]) {
              const Vec3d c = pose_vertex(model, pose, scene.contact_vertex);
              const auto& p = person.vertices[mannequin.palm_vertex(scene.hand)];
              const double off = std::hypot(p[0] - c[0], p[1] - c[1], p[2] - c[2]);
              if (clean) {
                palm_error = std::max(palm_error, off);
              } else {
                off_lo = std::min(off_lo, off);
                off_hi = std::max(off_hi, off);
                EXPECT_GE(off, 2.5) << name << " frame " << t;
                EXPECT_LE(off, 8.5) << name << " frame " << t;
              }
            }
            if (clean) {
              const auto n = body_facing_normal(to_reference_units(person, scene.height_cm).joints,
                                                BodyJoints{});
              ASSERT_TRUE(n) << name << " frame " << t;
              facing = std::max(facing, angle_deg(*n, into_front));
            }
          }
          if (clean) {
            EXPECT_LT(palm_error, 1.0) << name;
            EXPECT_LT(facing, 30.0) << name;
          }
          EXPECT_LT(foot, 1.0) << name;
          EXPECT_GE(in_frame, kFrameMargin) << name;
          worst_palm = std::max(worst_palm, palm_error);
          worst_facing = std::max(worst_facing, facing);
          worst_foot = std::max(worst_foot, foot);
          margin = std::min(margin, in_frame);
        }
      }
    }
    if (clean) {
      std::printf(
          "[ info ] clean %s: %zu scenes, opening %.1f-%.1f, palm %.3f cm, facing %.1f deg, "
          "foot step %.4f cm, frame margin %.0f px\n",
          category.c_str(), scenes, lo, hi, worst_palm, worst_facing, worst_foot, margin);
    } else {
      std::printf(
          "[ info ] d3d %s: %zu scenes, opening %.1f-%.1f, palm %.1f-%.1f cm off, foot step "
          "%.4f cm, frame margin %.0f px\n",
          category.c_str(), scenes, lo, hi, off_lo, off_hi, worst_foot, margin);
    }
  }
}

TEST(SynthSceneMotion, CleanEveryPartInRangeHeldFacedPlantedAndInFrame) {
  check_every_part(SynthPreset::Clean);
}

TEST(SynthSceneMotion, D3dEveryPartInRangePlantedAndInFrame) {
  check_every_part(SynthPreset::D3d);
}

TEST(SynthSceneMotion, ForcedModelOrPartOutOfRangeIsAnError) {
  SynthOptions options;
  options.model_index = 99;
  EXPECT_THROW(make_synth_scene(make_category_models("oven"), "oven", 0, options), Error);
  options.model_index = 0;
  options.part = 7;
  EXPECT_THROW(make_synth_scene(make_category_models("oven"), "oven", 0, options), Error);
}

// A video's moving part is of the joint type its category's motion is scored in (eval's
// motion_unit_of): the fridge with a freezer drawer (the only model with parts of both
// types) opens a door in every video, and forcing its drawer is an error saying why.
TEST(SynthSceneMotion, OnlyPartsOfTheCategorysJointTypeMove) {
  const auto models = make_category_models("refrigerator");
  std::size_t mixed = 0;
  for (uint32_t m = 0; m < models.size(); ++m) {
    const ArticulatedModel& model = models[m];
    std::optional<uint32_t> drawer;
    for (uint32_t k = 0; k < model.movable_count(); ++k)
      if (model.joints[k].type == JointType::Prismatic) drawer = k;
    if (!drawer) continue;
    ++mixed;
    SynthOptions options;
    options.model_index = m;
    for (uint32_t video = 0; video < 16; ++video) {
      const SynthScene scene = make_synth_scene(models, "refrigerator", video, options);
      EXPECT_EQ(model.joints[scene.part].type, JointType::Revolute) << model.id << " " << video;
    }
    options.part = *drawer;
    EXPECT_TRUE(throws_bad_input_with([&] { make_synth_scene(models, "refrigerator", 0, options); },
                                      {"model " + model.id + " part " + std::to_string(*drawer),
                                       "is not hinged", "refrigerator's moving part", "in deg"}));
  }
  EXPECT_EQ(mixed, 1u);  // the test sees the case it is about
}

// A drawer's opening stays within the fit's range term, which (as the reference's) allows
// 100 x the model-unit limit in cm whatever the object's size, as well as within the limit
// scaled to the object: 16 videos each of seeds 2 and 5, some with the scale along the
// drawer's axis above 105, where the two bounds part (before the cap seed 5's b108-0010
// opened 1.025 x the fit's bound; now it opens to the bound).
TEST(SynthSceneMotion, DrawerOpeningsStayWithinTheFitsRange) {
  const auto models = make_category_models("storage_prismatic");
  std::size_t scenes = 0, large = 0;
  double worst = 0;  // the largest opening over its bound
  for (const uint64_t seed : {2, 5}) {
    for (uint32_t video = 0; video < 16; ++video) {
      SynthOptions options;
      options.seed = seed;
      const SynthScene scene = make_synth_scene(models, "storage_prismatic", video, options);
      const ArticulatedModel& model = models[scene.model_index];
      const Joint& joint = model.joints[scene.part];
      const double opening = *std::max_element(scene.motion.begin(), scene.motion.end());
      const Vec3d axis{joint.axis[0] * scene.pose.s[0], joint.axis[1] * scene.pose.s[1],
                       joint.axis[2] * scene.pose.s[2]};
      const double scale = std::sqrt(dot(axis, axis));
      large += scale > 100.0 / 0.95;
      worst = std::max(worst, opening / (100.0 * joint.upper));
      ++scenes;
      EXPECT_LE(opening, 100.0 * joint.upper + 1e-6)  // (+ jointstate.txt's rounding)
          << scene.video_name << " seed " << seed << ": " << model.id << " part " << scene.part
          << ", scale along the axis " << scale;
    }
  }
  std::printf(
      "[ info ] %zu drawer scenes, %zu with the scale along the axis above 105; the largest "
      "opening %.3f of 100 x the limit\n",
      scenes, large, worst);
  EXPECT_GT(large, 0u);
}

// The issue's test, from the files: the facing normal that hoifit computes from joints3d
// (REFERENCE.md §2) points toward the object, within 30 degrees of R * n_front (the
// direction from the object's front into it), on every frame of a clean video of every
// category.
TEST(SynthSceneCleanFiles, FacingFromJoints3dPointsTowardTheObject) {
  const fs::path dir = make_temp_dir();
  SynthOptions options;
  options.preset = SynthPreset::Clean;
  options.frames = 6;
  options.seed = 4;
  write_synth_dataset(dir, options);
  for (const std::string& category : synth_categories()) {
    for (const auto& entry : fs::directory_iterator(dir / "videos" / category)) {
      const Video video = load_video(entry.path());
      ASSERT_TRUE(video.usable()) << entry.path();
      const ObjectAnnotation& a = *video.annotation;
      const Mat3d r = euler_rotation(a.pitch, a.yaw, a.roll);
      const Vec3d into_front{r[0][2], r[1][2], r[2][2]};
      double worst = 0;
      for (std::size_t t = 0; t < video.frame_count(); ++t) {
        ASSERT_TRUE(video.humans[t]);
        const auto n = body_facing_normal(video.humans[t]->joints, video.body.joints);
        ASSERT_TRUE(n);
        worst = std::max(worst, angle_deg(*n, into_front));
      }
      EXPECT_LT(worst, 30.0) << entry.path();
      std::printf("[ info ] %s: worst facing angle %.2f deg\n", category.c_str(), worst);
    }
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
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

// One frame (which the CLI refuses) wrote past the motion schedule's end through the API;
// two and three frames (bench search uses 3) have a still frame and a moving one.
TEST_F(SynthSceneFiles, OneFrameIsRefused) {
  SynthOptions options;
  options.frames = 1;
  EXPECT_TRUE(throws_bad_input_with(
      [&] { make_synth_scene(make_category_models("laptop"), "laptop", 0, options); },
      {"at least 2 frames, not 1"}));
  for (uint32_t frames : {2u, 3u}) {
    options.frames = frames;
    const SynthScene scene = make_synth_scene(make_category_models("laptop"), "laptop", 0, options);
    ASSERT_EQ(scene.motion.size(), frames);
    EXPECT_NE(scene.motion.back(), scene.motion.front());
  }
}

// synth.json records the options that decide the videos' content; a folder made with the
// same ones takes more videos and other categories (the videos already there are the same
// bytes), one made with others is refused before anything is written, unless replace; a
// folder with videos and no synth.json, or a corrupt one, is refused too.
TEST(SynthDataset, ManifestGuardsAgainstMixedDatasets) {
  const fs::path dir = make_temp_dir();
  SynthOptions options;
  options.preset = SynthPreset::Clean;
  options.categories = {"laptop"};
  options.frames = 2;
  options.seed = 3;
  ASSERT_EQ(write_synth_dataset(dir, options), 1u);
  EXPECT_EQ(read_file(dir / "synth.json"), synth_manifest_json(options));
  const std::string first = read_file(dir / "videos" / "laptop" / "b003-0001" / "3d_info.txt");
  options.videos = 2;
  options.categories = {"laptop", "oven"};
  ASSERT_EQ(write_synth_dataset(dir, options), 4u);
  EXPECT_EQ(read_file(dir / "videos" / "laptop" / "b003-0001" / "3d_info.txt"), first);

  SynthOptions other = options;
  other.preset = SynthPreset::D3d;
  other.seed = 4;
  EXPECT_TRUE(throws_bad_input_with([&] { write_synth_dataset(dir, other); },
                                    {(dir / "synth.json").string(),
                                     "made with other options (preset \"clean\", now \"d3d\", "
                                     "seed 3, now 4)",
                                     "use another --out, or --replace"}));
  EXPECT_EQ(read_file(dir / "videos" / "laptop" / "b003-0001" / "3d_info.txt"), first);
  EXPECT_EQ(read_file(dir / "synth.json"), synth_manifest_json(options));
  other.replace = true;
  other.categories = {"laptop"};
  other.videos = 1;
  ASSERT_EQ(write_synth_dataset(dir, other), 1u);
  EXPECT_EQ(list_directories(dir / "videos"), std::vector<fs::path>{dir / "videos" / "laptop"});
  EXPECT_NE(read_file(dir / "videos" / "laptop" / "b003-0001" / "3d_info.txt"), first);
  EXPECT_EQ(read_file(dir / "synth.json"), synth_manifest_json(other));

  test::write_text(dir / "synth.json", "{\"preset\": ");
  EXPECT_TRUE(
      throws_bad_input_with([&] { write_synth_dataset(dir, other); },
                            {(dir / "synth.json").string(), "not a hoifit synth manifest"}));
  // Another tool's JSON object is no proof either: --replace removes nothing.
  test::write_text(dir / "synth.json", R"({"name": "my project"})");
  EXPECT_TRUE(
      throws_bad_input_with([&] { write_synth_dataset(dir, other); },
                            {(dir / "synth.json").string(), "not a hoifit synth manifest"}));
  EXPECT_TRUE(fs::is_directory(dir / "videos" / "laptop" / "b003-0001"));
  fs::remove(dir / "synth.json");
  EXPECT_TRUE(throws_bad_input_with([&] { write_synth_dataset(dir, other); },
                                    {(dir / "videos").string(), "no synth.json"}));
  // Without videos, CAD models there are someone else's too; an empty category folder is
  // no video.
  fs::remove_all(dir / "videos");
  fs::create_directories(dir / "videos" / "laptop");
  EXPECT_TRUE(throws_bad_input_with([&] { write_synth_dataset(dir, other); },
                                    {(dir / "cad").string(), "holds CAD models", "no synth.json"}));
  fs::remove_all(dir / "cad");
  EXPECT_EQ(write_synth_dataset(dir, other), 1u);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

// The command line: a small clean run writes the layout; bad options are exit status 2.
TEST(SynthSceneCli, WritesTheLayout) {
  const fs::path dir = make_temp_dir();
  const std::string binary = std::string("'") + HOIFIT_BINARY + "'";
  const std::string run = binary + " synth --out '" + dir.string() +
                          "' --preset clean --categories laptop --frames 6 --seed 5 >/dev/null";
  ASSERT_EQ(std::system(run.c_str()), 0);
  // Written again with fewer frames (spaces and a repeat in the list): refused, since its
  // videos would mix with the first run's, and nothing changes; with --replace the video is
  // replaced whole, none of the longer run's frames left.
  const fs::path log = dir / "log.txt";
  const std::string again =
      binary + " synth --out '" + dir.string() +
      "' --preset clean --categories ' laptop,laptop' --frames 4 --seed 5 >'" + log.string() + "'";
  const int refused = std::system((again + " 2>'" + (dir / "err.txt").string() + "'").c_str());
  EXPECT_TRUE(WIFEXITED(refused) && WEXITSTATUS(refused) == 2);
  std::string err = read_file(dir / "err.txt");
  if (!err.empty() && err.back() == '\n') err.pop_back();  // one line
  EXPECT_TRUE(test::message_has(err, {"synth.json: the dataset there was made with other options "
                                      "(frames 6, now 4)",
                                      "--replace"}))
      << read_file(dir / "err.txt");
  EXPECT_EQ(list_files(dir / "videos" / "laptop" / "b003-0001" / "frames", ".jpg").size(), 6u);
  ASSERT_EQ(std::system((again + " --replace").c_str()), 0);
  EXPECT_EQ(read_file(log), "wrote 1 videos to " + (dir / "videos").string() + "\n");
  const fs::path video = dir / "videos" / "laptop" / "b003-0001";
  EXPECT_EQ(list_files(video / "frames", ".jpg").size(), 4u);
  EXPECT_EQ(list_directories(dir / "videos" / "laptop").size(), 1u);
  for (const char* file : {"3d_info.txt", "jointstate.txt", "body.json", "frames/0003.jpg",
                           "gt_mask/0003_object_mask.npy", "smplv2d/0003.npy",
                           "smplmesh/0003.obj", "joints3d/0003.npy"})
    EXPECT_TRUE(fs::is_regular_file(video / file)) << file;
  EXPECT_EQ(list_cad_models(dir / "cad", "laptop").size(),
            make_category_models("laptop").size());
  EXPECT_TRUE(load_video(video).usable());
  // One rendering thread gives the same bytes.
  const fs::path one = make_temp_dir();
  ASSERT_EQ(std::system((binary + " synth --out '" + one.string() +
                         "' --preset clean --categories laptop --frames 4 --seed 5 --threads 1 "
                         ">/dev/null")
                            .c_str()),
            0);
  std::size_t compared = 0;
  for (const auto& entry : fs::recursive_directory_iterator(one)) {
    if (!entry.is_regular_file()) continue;
    const fs::path relative = fs::relative(entry.path(), one);
    EXPECT_EQ(read_file(entry.path()), read_file(dir / relative)) << relative;
    ++compared;
  }
  EXPECT_GT(compared, 20u);
  std::error_code ec;
  fs::remove_all(one, ec);
  const std::string bad = binary + " synth --out '" + dir.string() + "' --preset noisy 2>/dev/null";
  const int status = std::system(bad.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2);
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace hoifit::test
