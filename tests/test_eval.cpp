// The evaluation (eval.hpp): the metrics against hand-computed values, the per-category
// summaries, the walk over OUT_DIR and DATA_ROOT with its failures, the reports and the CLI.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "hoifit/eval.hpp"
#include "test_util.hpp"

namespace hoifit {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;
using TempDir = test::TaggedTempDir<"hoifit_eval">;

constexpr double kDeg = std::numbers::pi / 180.0;

Matrix3 rx(double a) {
  return {{{1, 0, 0}, {0, std::cos(a), -std::sin(a)}, {0, std::sin(a), std::cos(a)}}};
}
Matrix3 ry(double a) {
  return {{{std::cos(a), 0, std::sin(a)}, {0, 1, 0}, {-std::sin(a), 0, std::cos(a)}}};
}
Matrix3 rz(double a) {
  return {{{std::cos(a), -std::sin(a), 0}, {std::sin(a), std::cos(a), 0}, {0, 0, 1}}};
}
Matrix3 mul(const Matrix3& a, const Matrix3& b) {
  Matrix3 m{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) m[i][j] += a[i][k] * b[k][j];
  return m;
}
const Matrix3 kIdentity = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};

// ---------------------------------------------------------------------------------------
// Ground truth and results on disk
// ---------------------------------------------------------------------------------------

struct Truth {
  double pitch = 0.1, yaw = -0.4, roll = 0.05;
  std::array<double, 3> translation_m = {0.1, -0.2, 2.5};
  std::array<double, 3> dimensions_cm = {60, 85, 58};
  std::string cad = "10797";
  unsigned part = 0;
  std::vector<double> motion = {0, 10, 20, 30};
};

std::string info_text(const Truth& t) {
  char text[2048];
  std::snprintf(text, sizeof text,
                "# header\n# header\n# header\npitch: %.9f\nyaw: %.9f\nroll: %.9f\n"
                "x: %.9f\ny: %.9f\nz: %.9f\ndimensions: %.9f %.9f %.9f\ncad: %s\npart: %u\n"
                "fx: 1000\nfy: 1000\n",
                t.pitch, t.yaw, t.roll, t.translation_m[0], t.translation_m[1], t.translation_m[2],
                t.dimensions_cm[0], t.dimensions_cm[1], t.dimensions_cm[2], t.cad.c_str(), t.part);
  return text;
}

void write_truth(const fs::path& video_dir, const Truth& t) {
  test::write_text(video_dir / "3d_info.txt", info_text(t));
  std::string motion;
  for (double m : t.motion) motion += std::to_string(m) + "\n";
  test::write_text(video_dir / "jointstate.txt", motion);
}

GroundTruth ground_truth(const Truth& t) {
  GroundTruth g;
  g.annotation = parse_3d_info(info_text(t), "3d_info.txt");
  g.part_motion = t.motion;
  return g;
}

// A result that matches `t` exactly, for `video` of `category`.
FitResult matching_result(const std::string& video, const std::string& category, const Truth& t) {
  FitResult r;
  r.video = video;
  r.category = category;
  r.backend = "cpu";
  r.device = "cpu";
  r.frames = uint32_t(t.motion.size());
  r.mask_size = 256;
  r.cad_id = t.cad;
  r.part = t.part;
  r.rotation = rotation_xyz(t.pitch, t.yaw, t.roll);
  r.euler_xyz_rad = {t.pitch, t.yaw, t.roll};
  r.translation_cm = {100 * t.translation_m[0], 100 * t.translation_m[1], 100 * t.translation_m[2]};
  r.dimensions_cm = t.dimensions_cm;
  r.scale = t.dimensions_cm;
  r.part_motion = t.motion;
  r.motion_unit = std::string(motion_unit_of(category));
  r.window_source = "auto";
  r.human_translation_cm.assign(r.frames, std::nullopt);
  return r;
}

// ---------------------------------------------------------------------------------------
// Metrics
// ---------------------------------------------------------------------------------------

TEST(EvalMetrics, RotationXyzIsRxRyRz) {
  const Matrix3 expected = mul(mul(rx(0.3), ry(-1.1)), rz(2.0));
  const Matrix3 r = rotation_xyz(0.3, -1.1, 2.0);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(r[i][j], expected[i][j], 1e-15) << i << "," << j;
  // Ry(90 deg) alone: x -> -z (third row of the first column).
  const Matrix3 y = rotation_xyz(0, std::numbers::pi / 2, 0);
  EXPECT_NEAR(y[2][0], -1.0, 1e-15);
  EXPECT_NEAR(y[0][2], 1.0, 1e-15);
}

TEST(EvalMetrics, GeodesicAngleOfKnownPairs) {
  // Rx(90)^T Ry(90) = [[0,0,1],[-1,0,0],[0,-1,0]]: trace 0, so cos = -1/2: 120 degrees.
  EXPECT_NEAR(geodesic_angle_deg(rx(90 * kDeg), ry(90 * kDeg)), 120.0, 1e-12);
  EXPECT_NEAR(geodesic_angle_deg(kIdentity, rz(30 * kDeg)), 30.0, 1e-12);
  EXPECT_NEAR(geodesic_angle_deg(rz(30 * kDeg), kIdentity), 30.0, 1e-12);
  EXPECT_EQ(geodesic_angle_deg(kIdentity, kIdentity), 0.0);
  // A rotation composed on either side of the truth moves it by that rotation's angle.
  const Matrix3 truth = rotation_xyz(0.1, 0.2, 0.3);
  EXPECT_NEAR(geodesic_angle_deg(truth, mul(truth, rx(40 * kDeg))), 40.0, 1e-11);
  EXPECT_NEAR(geodesic_angle_deg(truth, mul(ry(25 * kDeg), truth)), 25.0, 1e-11);
  // Accurate at both ends, where acos((trace - 1) / 2) is not.
  EXPECT_NEAR(geodesic_angle_deg(kIdentity, rz(1e-7 * kDeg)), 1e-7, 1e-15);
  EXPECT_NEAR(geodesic_angle_deg(kIdentity, rz(179.9999 * kDeg)), 179.9999, 1e-9);
  EXPECT_NEAR(geodesic_angle_deg(kIdentity, rz(std::numbers::pi)), 180.0, 1e-12);
}

TEST(EvalMetrics, RotationDefect) {
  EXPECT_LT(rotation_defect(rotation_xyz(1, 2, 3)), 1e-15);
  Matrix3 scaled = kIdentity;
  scaled[0][0] = 1.01;  // column 0 has squared length 1.0201
  EXPECT_NEAR(rotation_defect(scaled), 0.0201, 1e-12);
  Matrix3 mirror = kIdentity;
  mirror[2][2] = -1;
  EXPECT_TRUE(std::isinf(rotation_defect(mirror)));
  EXPECT_TRUE(std::isinf(rotation_defect(Matrix3{})));
  Matrix3 nan = kIdentity;
  nan[1][1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(std::isinf(rotation_defect(nan)));
}

TEST(EvalMetrics, LocationMotionDimension) {
  EXPECT_DOUBLE_EQ(location_error_cm({3, 4, 12}, {0, 0, 0}), 13.0);
  EXPECT_DOUBLE_EQ(location_error_cm({1, 2, 250}, {4, 6, 250}), 5.0);
  const std::vector<double> est = {0, 10, 20}, gt = {1, 8, 26};
  EXPECT_DOUBLE_EQ(motion_error(est, gt), 3.0);  // (1 + 2 + 6) / 3
  // Signed values: -10 against +10 is 20 off (the sign is not dropped).
  const std::vector<double> neg = {-10}, pos = {10};
  EXPECT_DOUBLE_EQ(motion_error(neg, pos), 20.0);
  EXPECT_DOUBLE_EQ(dimension_error_cm({60, 80, 50}, {62, 77, 50}), 5.0 / 3.0);
  const std::vector<double> two = {1, 2};
  EXPECT_TRUE(test::throws_with([&] { motion_error(two, gt); }, {"2 estimates for 3"}));
  EXPECT_EQ(motion_unit_of("storage_prismatic"), "cm");
  EXPECT_EQ(motion_unit_of("storage_revolute"), "deg");
  EXPECT_EQ(motion_unit_of("laptop"), "deg");
}

TEST(EvalMetrics, EvaluateVideoAgainstHandComputedValues) {
  const Truth t;  // centre (10, -20, 250) cm
  FitResult r = matching_result("b001-0001", "dishwasher", t);
  VideoMetrics m = evaluate_video(r, ground_truth(t), "dishwasher");
  EXPECT_TRUE(m.cad_correct);
  EXPECT_NEAR(m.orientation_deg, 0.0, 1e-6);
  EXPECT_NEAR(m.location_cm, 0.0, 1e-9);
  EXPECT_EQ(m.motion, 0.0);
  EXPECT_NEAR(m.dimension_cm, 0.0, 1e-9);

  const Matrix3 truth_r = rotation_xyz(t.pitch, t.yaw, t.roll);
  r.rotation = mul(truth_r, rz(15 * kDeg));
  r.translation_cm = {13, -16, 250};  // 3, 4, 0 off: 5 cm
  r.part_motion = {2, 8, 20, 34};     // |2| + |-2| + 0 + |4| = 8, over 4 frames: 2 deg
  r.dimensions_cm = {63, 85, 52};     // 3 + 0 + 6 = 9, over 3 axes: 3 cm
  r.cad_id = "010797";                // compared as text, like the reference
  m = evaluate_video(r, ground_truth(t), "dishwasher");
  EXPECT_FALSE(m.cad_correct);
  EXPECT_NEAR(m.orientation_deg, 15.0, 1e-6);  // 3d_info.txt keeps 9 decimals
  EXPECT_NEAR(m.location_cm, 5.0, 1e-6);
  EXPECT_NEAR(m.motion, 2.0, 1e-12);
  EXPECT_NEAR(m.dimension_cm, 3.0, 1e-9);

  // Prismatic: cm.
  Truth p;
  p.motion = {0, 5, 10};
  r = matching_result("b108-0001", "storage_prismatic", p);
  EXPECT_EQ(r.motion_unit, "cm");
  r.part_motion = {1, 5, 13};
  EXPECT_NEAR(evaluate_video(r, ground_truth(p), "storage_prismatic").motion, 4.0 / 3.0, 1e-12);
}

TEST(EvalMetrics, EvaluateVideoRefusesWhatCannotBeCompared) {
  const Truth t;
  const GroundTruth gt = ground_truth(t);
  const FitResult good = matching_result("b001-0001", "dishwasher", t);
  const auto refuses = [&](const FitResult& r, std::vector<std::string_view> parts,
                           std::string_view category = "dishwasher") {
    return test::throws_bad_input_with([&] { evaluate_video(r, gt, category); }, parts);
  };
  FitResult r = good;
  r.part_motion.pop_back();
  EXPECT_TRUE(refuses(r, {"part_motion has 3 values, but jointstate.txt has 4"}));
  EXPECT_TRUE(refuses(good,
                      {"motion_unit is \"deg\", but storage_prismatic's part motion is in cm"},
                      "storage_prismatic"));
  r = good;
  r.part_motion[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(refuses(r, {"part_motion is not finite"}));
  r = good;
  r.translation_cm[1] = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(refuses(r, {"object.translation_cm is not finite"}));
  r = good;
  r.dimensions_cm[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(refuses(r, {"object.dimensions_cm is not finite"}));
  r = good;
  for (auto& row : r.rotation)
    for (double& v : row) v *= 1.01;
  EXPECT_TRUE(refuses(r, {"object.rotation is not a rotation matrix (max |R^T R - I| = 0.0201)"}));
  r = good;
  r.rotation = Matrix3{};
  EXPECT_TRUE(refuses(r, {"object.rotation is not a rotation matrix (not finite, or det <= 0)"}));
}

// ---------------------------------------------------------------------------------------
// Summaries
// ---------------------------------------------------------------------------------------

VideoEvaluation evaluated(const std::string& video, const std::string& category, bool right,
                          double o, double l, double m, double d) {
  VideoEvaluation v;
  v.video = video;
  v.category = category;
  v.motion_unit = std::string(motion_unit_of(category));
  v.metrics = {right, o, l, m, d};
  return v;
}

VideoEvaluation failed(const std::string& video, const std::string& category) {
  VideoEvaluation v;
  v.video = video;
  v.category = category;
  v.motion_unit = std::string(motion_unit_of(category));
  v.failure = "out/" + video + "/result.json: no such file";
  return v;
}

// dishwasher: two right (errors 10/20/5/2 and 20/40/15/4), one wrong model (90/100/50/30),
// one failure; storage_prismatic: one right (4/6/2 cm/1); in scrambled order.
std::vector<VideoEvaluation> sample_videos() {
  return {evaluated("b108-0001", "storage_prismatic", true, 4, 6, 2, 1),
          failed("b001-10", "dishwasher"),
          evaluated("b001-9", "dishwasher", false, 90, 100, 50, 30),
          evaluated("b001-2", "dishwasher", true, 20, 40, 15, 4),
          evaluated("b001-1", "dishwasher", true, 10, 20, 5, 2)};
}

TEST(EvalSummary, RightModelOnlyAndAllVideos) {
  const Evaluation e = summarise(sample_videos());
  ASSERT_EQ(e.videos.size(), 5u);
  // Table order (dishwasher before storage_prismatic), natural order within a category.
  EXPECT_EQ(e.videos[0].video, "b001-1");
  EXPECT_EQ(e.videos[1].video, "b001-2");
  EXPECT_EQ(e.videos[2].video, "b001-9");
  EXPECT_EQ(e.videos[3].video, "b001-10");
  EXPECT_EQ(e.videos[4].video, "b108-0001");

  ASSERT_EQ(e.categories.size(), 2u);
  const CategorySummary& d = e.categories[0];
  EXPECT_EQ(d.category, "dishwasher");
  EXPECT_EQ(d.videos, 4u);
  EXPECT_EQ(d.failures, 1u);
  EXPECT_EQ(d.right_model, 2u);
  EXPECT_DOUBLE_EQ(*d.cad_accuracy, 50.0);  // 2 of 4: the failure counts as wrong
  EXPECT_EQ(d.motion_unit, "deg");
  EXPECT_EQ(d.right.videos, 2u);
  EXPECT_DOUBLE_EQ(*d.right.orientation_deg, 15.0);
  EXPECT_DOUBLE_EQ(*d.right.location_cm, 30.0);
  EXPECT_DOUBLE_EQ(*d.right.motion, 10.0);
  EXPECT_DOUBLE_EQ(*d.right.dimension_cm, 3.0);
  EXPECT_EQ(d.all.videos, 3u);
  EXPECT_DOUBLE_EQ(*d.all.orientation_deg, 40.0);
  EXPECT_DOUBLE_EQ(*d.all.location_cm, 160.0 / 3.0);
  EXPECT_DOUBLE_EQ(*d.all.motion, 70.0 / 3.0);
  EXPECT_DOUBLE_EQ(*d.all.dimension_cm, 12.0);

  const CategorySummary& p = e.categories[1];
  EXPECT_EQ(p.category, "storage_prismatic");
  EXPECT_EQ(p.motion_unit, "cm");
  EXPECT_DOUBLE_EQ(*p.cad_accuracy, 100.0);
  EXPECT_DOUBLE_EQ(*p.right.motion, 2.0);

  // The average row: the mean of the rows; motion without storage_prismatic.
  const CategorySummary& a = e.average;
  EXPECT_EQ(a.category, "average");
  EXPECT_EQ(a.videos, 5u);
  EXPECT_EQ(a.failures, 1u);
  EXPECT_EQ(a.right_model, 3u);
  EXPECT_EQ(a.motion_unit, "deg");
  EXPECT_DOUBLE_EQ(*a.cad_accuracy, 75.0);
  EXPECT_DOUBLE_EQ(*a.right.orientation_deg, 9.5);
  EXPECT_DOUBLE_EQ(*a.right.location_cm, 18.0);
  EXPECT_DOUBLE_EQ(*a.right.motion, 10.0);
  EXPECT_DOUBLE_EQ(*a.right.dimension_cm, 2.0);
  EXPECT_DOUBLE_EQ(*a.all.orientation_deg, 22.0);
  EXPECT_DOUBLE_EQ(*a.all.motion, 70.0 / 3.0);
}

TEST(EvalSummary, CategoryWithoutARightModelHasNoErrors) {
  const Evaluation e =
      summarise({evaluated("b003-1", "laptop", false, 1, 2, 3, 4), failed("b003-2", "laptop")});
  ASSERT_EQ(e.categories.size(), 1u);
  EXPECT_DOUBLE_EQ(*e.categories[0].cad_accuracy, 0.0);
  EXPECT_FALSE(e.categories[0].right.orientation_deg.has_value());
  EXPECT_FALSE(e.average.right.motion.has_value());
  EXPECT_DOUBLE_EQ(*e.categories[0].all.orientation_deg, 1.0);

  const Evaluation empty = summarise({});
  EXPECT_TRUE(empty.categories.empty());
  EXPECT_FALSE(empty.average.cad_accuracy.has_value());
}

TEST(EvalSummary, PaperTable) {
  ASSERT_EQ(paper_table().size(), 10u);
  EXPECT_EQ(table_categories().size(), 9u);
  for (std::size_t i = 0; i < 9; ++i) EXPECT_EQ(paper_table()[i].category, table_categories()[i]);
  const PaperRow* prismatic = paper_row("storage_prismatic");
  ASSERT_NE(prismatic, nullptr);
  EXPECT_DOUBLE_EQ(prismatic->motion, 3.402);
  EXPECT_DOUBLE_EQ(*paper_row("dishwasher")->cad_accuracy, 90.91);
  EXPECT_DOUBLE_EQ(paper_row("average")->orientation_deg, 18.021);
  EXPECT_EQ(paper_row("sofa"), nullptr);
  // The paper's motion average is the mean of its eight revolute rows.
  double sum = 0;
  for (std::size_t i = 0; i < 8; ++i) sum += paper_table()[i].motion;
  EXPECT_NEAR(sum / 8, paper_row("average")->motion, 5e-4);
}

// ---------------------------------------------------------------------------------------
// A whole output folder
// ---------------------------------------------------------------------------------------

// DATA_ROOT with dishwasher (4 videos) and storage_prismatic (1), and OUT_DIR with: a good
// result with the right model, one with another model, a missing one, a corrupt one, a
// result for another video; a video without ground truth; an extra result folder.
class EvalFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    data_ = dir_.path() / "data";
    out_ = dir_.path() / "out";
    Truth t;
    write_truth(data_ / "dishwasher" / "b001-0001", t);
    FitResult good = matching_result("b001-0001", "dishwasher", t);
    good.translation_cm[2] += 12;  // 12 cm off
    put_result(out_ / "b001-0001" / "result.json", ok(good));

    write_truth(data_ / "dishwasher" / "b001-0002", t);
    FitResult wrong = matching_result("b001-0002", "dishwasher", t);
    wrong.cad_id = "11700";
    wrong.dimensions_cm[0] += 30;  // 10 cm mean
    put_result(out_ / "b001-0002" / "result.json", ok(wrong));

    write_truth(data_ / "dishwasher" / "b001-0003", t);  // no result

    write_truth(data_ / "dishwasher" / "b001-0004", t);
    test::write_text(out_ / "b001-0004" / "result.json", "{\"schema\": \"hoifit-result/1\"");

    fs::create_directories(data_ / "dishwasher" / "b001-0005");  // no ground truth
    put_result(out_ / "b001-0005" / "result.json",
               ok(matching_result("b001-0005", "dishwasher", t)));

    Truth p;
    p.motion = {0, 5, 10};
    write_truth(data_ / "storage_prismatic" / "b108-0001", p);
    // A result that says it is another video's.
    put_result(out_ / "b108-0001" / "result.json",
               ok(matching_result("b108-0002", "storage_prismatic", p)));

    fs::create_directories(data_ / "cad");                     // not a category
    fs::create_directories(data_ / "dishwasher" / ".ipynb_checkpoints");  // hidden: no video
    put_result(out_ / "b009-0001" / "result.json", ok(good));  // no such video
    fs::create_directories(out_ / "pictures");                 // no result.json
  }
  static FitResult ok(FitResult r) {
    r.human_translation_cm.assign(r.frames, std::nullopt);
    return r;
  }
  static void put_result(const fs::path& path, const FitResult& r) {
    fs::create_directories(path.parent_path());
    write_result(path, r);
  }

  TempDir dir_;
  fs::path data_, out_;
};

TEST_F(EvalFolder, FailuresAreCountedAndListed) {
  const Evaluation e = evaluate_results(out_, data_);
  ASSERT_EQ(e.videos.size(), 6u);
  ASSERT_EQ(e.categories.size(), 2u);
  const CategorySummary& d = e.categories[0];
  EXPECT_EQ(d.videos, 5u);
  EXPECT_EQ(d.failures, 3u);
  EXPECT_EQ(d.right_model, 1u);
  EXPECT_DOUBLE_EQ(*d.cad_accuracy, 20.0);
  EXPECT_NEAR(*d.right.location_cm, 12.0, 1e-9);
  EXPECT_NEAR(*d.right.dimension_cm, 0.0, 1e-9);
  EXPECT_EQ(d.all.videos, 2u);
  EXPECT_NEAR(*d.all.dimension_cm, 5.0, 1e-9);
  EXPECT_NEAR(*d.all.location_cm, 6.0, 1e-9);
  EXPECT_EQ(e.categories[1].failures, 1u);
  EXPECT_FALSE(e.categories[1].cad_accuracy.value_or(1) > 0);

  const auto& v = e.videos;
  EXPECT_FALSE(v[0].failed());
  EXPECT_TRUE(v[0].metrics.cad_correct);
  EXPECT_FALSE(v[1].failed());
  EXPECT_FALSE(v[1].metrics.cad_correct);
  EXPECT_EQ(v[1].cad_id, "11700");
  EXPECT_EQ(v[1].gt_cad_id, "10797");
  EXPECT_TRUE(test::message_has(v[2].failure, {"b001-0003", "result.json: no such file"}));
  EXPECT_TRUE(test::message_has(v[3].failure, {"b001-0004", "result.json: invalid JSON"}));
  EXPECT_TRUE(test::message_has(v[4].failure, {"b001-0005", "3d_info.txt: no such file"}));
  EXPECT_TRUE(test::message_has(
      v[5].failure,
      {"b108-0001/result.json: the result is for video 'b108-0002', not 'b108-0001'"}));

  ASSERT_EQ(e.notes.size(), 2u);
  EXPECT_TRUE(test::message_has(e.notes[0], {"cad: not a category folder (ignored)"}));
  EXPECT_TRUE(test::message_has(e.notes[1], {"b009-0001", "no video 'b009-0001'"}));
}

// Results fitted with different settings are noted, one line per setting (the per-video
// ones aside), with how many results have each value and which; results alike are not.
// Weights are compared within a category (the config's are per category).
TEST(EvalSettings, DifferentSettingsAreNotedOnePerSetting) {
  auto video = [](const std::string& name, const std::string& settings,
                  const std::string& category = "laptop") {
    VideoEvaluation v;
    v.video = name;
    v.category = category;
    v.settings_json = settings;
    return v;
  };
  const std::string a =
      R"({"iterations": 200, "weights": {"facing": 0.5, "mask": 80},)"
      R"( "device": "cpu", "focal_px": 1000, "window_how": "x", "mask_size": 256})";
  const std::string b = R"({"iterations": 100, "weights": {"facing": 0.5, "mask": 80},)"
                        R"( "device": "lavapipe", "focal_px": 1200, "window_how": "y"})";
  const std::string c = R"({"iterations": 200, "weights": {"facing": 0.25, "mask": 80},)"
                        R"( "backend": "vulkan"})";
  // Alike but for per-video settings, or a result not read (""), or weights that differ
  // between categories: nothing to note.
  std::string a2 = a;
  a2.replace(a2.find("1000"), 4, "1500");
  a2.replace(a2.find("256"), 3, "128");
  EXPECT_TRUE(settings_notes({video("v1", a), video("v2", a2), video("v3", "")}).empty());
  std::string a3 = a;
  a3.replace(a3.find("0.5"), 3, "0.1");
  EXPECT_TRUE(settings_notes({video("v1", a), video("v2", a3, "oven")}).empty());

  const std::vector<std::string> notes =
      settings_notes({video("v1", a), video("v2", b), video("v3", a), video("v4", c),
                      video("v5", a), video("v6", a3, "oven")});
  ASSERT_EQ(notes.size(), 3u) << ::testing::PrintToString(notes);
  EXPECT_TRUE(test::message_has(notes[0], {"different settings: backend \"vulkan\" (1: v4), "
                                           "absent (5: v1, v2, v3, ...)"}))
      << notes[0];
  EXPECT_TRUE(test::message_has(notes[1], {"iterations 100 (1: v2), 200 (5: v1, v3, v4, ...)"}))
      << notes[1];
  EXPECT_TRUE(test::message_has(
      notes[2], {"weights.facing of laptop 0.25 (1: v4), 0.5 (4: v1, v2, v3, ...)"}))
      << notes[2];
}

// Close model choices are one note naming each video, the first ten; none when none are.
TEST(EvalSettings, CloseModelChoicesAreNoted) {
  std::vector<VideoEvaluation> videos;
  for (int i = 0; i < 13; ++i) {
    VideoEvaluation v;
    v.video = "b003-" + std::to_string(1000 + i).substr(1);
    v.cad_id = "2003";
    if (i != 1) v.margin = ModelMargin{"lowest mask term", 0.04, i == 0 ? 0.05 : 0.0404, "2001"};
    videos.push_back(v);
  }
  EXPECT_TRUE(close_model_notes({videos[0], videos[1]}).empty());
  const std::vector<std::string> notes = close_model_notes(videos);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_TRUE(
      test::message_has(notes[0], {"close model choices (11; the next model within 2 %",
                                   "b003-002 chose 2003, 2001 +1.00 %; b003-003", "; 1 more"}))
      << notes[0];
  EXPECT_EQ(notes[0].find("b003-000 "), std::string::npos);  // +25 %: not close
}

TEST_F(EvalFolder, DifferentSettingsAreNotedInTheReport) {
  FitResult r = read_result(out_ / "b001-0001" / "result.json");
  r.settings_json = R"({"iterations": 100})";
  put_result(out_ / "b001-0001" / "result.json", r);
  r = read_result(out_ / "b001-0002" / "result.json");
  r.settings_json = R"({"iterations": 200})";
  put_result(out_ / "b001-0002" / "result.json", r);
  const Evaluation e = evaluate_results(out_, data_);
  // b001-0005 (a result without ground truth) counts; b108-0001's result is another video's
  // and does not.
  const std::string line =
      "the results were fitted with different settings: iterations 100 (1: b001-0001), 200 (1: "
      "b001-0002), absent (1: b001-0005)";
  EXPECT_NE(std::find(e.notes.begin(), e.notes.end(), line), e.notes.end())
      << ::testing::PrintToString(e.notes);
  EXPECT_NE(format_markdown(e, false).find("- " + line + "\n"), std::string::npos);
}

TEST_F(EvalFolder, BadFoldersAreBadInput) {
  EXPECT_TRUE(test::throws_bad_input_with([&] { evaluate_results(out_, dir_.path() / "nowhere"); },
                                          {"nowhere", "no such directory"}));
  EXPECT_TRUE(test::throws_bad_input_with([&] { evaluate_results(dir_.path() / "nothing", data_); },
                                          {"nothing", "no such directory"}));
  EXPECT_TRUE(test::throws_bad_input_with([&] { evaluate_results(out_, out_); },
                                          {"no category folder", "DATA_ROOT/<category>/<video>/"}));
}

TEST_F(EvalFolder, JsonHasTheDocumentedKeys) {
  const Json doc = evaluation_json(evaluate_results(out_, data_), true);
  for (const char* key : {"per_category", "average", "per_video", "failures", "notes"}) {
    EXPECT_TRUE(doc.contains(key)) << key;
  }
  ASSERT_TRUE(doc["per_category"].contains("dishwasher"));
  ASSERT_TRUE(doc["per_category"].contains("storage_prismatic"));
  for (const Json& row : {doc["per_category"]["dishwasher"], doc["average"]}) {
    for (const char* key :
         {"videos", "failures", "cad_accuracy", "orientation_deg", "location_cm", "motion",
          "motion_unit", "dimension_cm", "right_model_videos", "all_videos", "paper"}) {
      EXPECT_TRUE(row.contains(key)) << key;
    }
  }
  // One model per result here: no margin.
  EXPECT_TRUE(doc["per_video"]["b001-0001"].contains("model_margin"));
  EXPECT_TRUE(doc["per_video"]["b001-0001"]["model_margin"].is_null());
  const Json& d = doc["per_category"]["dishwasher"];
  EXPECT_EQ(d["videos"], 5);
  EXPECT_EQ(d["failures"], 3);
  EXPECT_DOUBLE_EQ(d["cad_accuracy"].get<double>(), 20.0);  // percent
  EXPECT_NEAR(d["location_cm"].get<double>(), 12.0, 1e-9);
  EXPECT_EQ(d["motion_unit"], "deg");
  EXPECT_NEAR(d["all_videos"]["dimension_cm"].get<double>(), 5.0, 1e-9);
  EXPECT_DOUBLE_EQ(d["paper"]["orientation_deg"].get<double>(), 10.134);
  EXPECT_EQ(doc["per_category"]["storage_prismatic"]["motion_unit"], "cm");
  EXPECT_TRUE(doc["per_category"]["storage_prismatic"]["orientation_deg"].is_null());
  EXPECT_EQ(doc["average"]["videos"], 6);
  EXPECT_EQ(doc["average"]["paper"]["location_cm"], 29.782);

  const Json& video = doc["per_video"]["b001-0002"];
  EXPECT_EQ(video["cad_correct"], false);
  EXPECT_EQ(video["cad_id"], "11700");
  EXPECT_EQ(video["gt_cad_id"], "10797");
  EXPECT_NEAR(video["dimension_cm"].get<double>(), 10.0, 1e-9);
  EXPECT_TRUE(doc["per_video"]["b001-0003"]["failed"].get<bool>());
  EXPECT_TRUE(doc["per_video"]["b001-0003"]["orientation_deg"].is_null());
  EXPECT_EQ(doc["failures"].size(), 4u);
  EXPECT_EQ(doc["failures"][0]["video"], "b001-0003");

  const Json plain = evaluation_json(evaluate_results(out_, data_), false);
  EXPECT_FALSE(plain["average"].contains("paper"));
}

TEST_F(EvalFolder, MarkdownHasThePapersLayout) {
  const std::string md = format_markdown(evaluate_results(out_, data_), true);
  EXPECT_NE(md.find("| category | videos | failed | CAD acc. (%) | paper | right model | "
                    "orient. (deg) | paper | location (cm) | paper | motion (deg/cm) | paper | "
                    "dimension (cm) | paper |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| dishwasher | 5 | 3 | 20.00 | 90.91 | 1 | 0.000 | 10.134 | 12.000 | "
                    "20.941 | 0.000 | 12.158 | 0.000 | 12.287 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| storage_prismatic | 1 | 1 | 0.00 | - | 0 | - | 19.252 | - | 23.785 | - | "
                    "3.402 cm | - | 14.210 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| average | 6 | 4 |"), std::string::npos) << md;
  EXPECT_NE(md.find("Errors over all evaluated videos"), std::string::npos);
  EXPECT_NE(md.find("## Failures (4)"), std::string::npos);
  EXPECT_NE(md.find("- b001-0003 (dishwasher): "), std::string::npos);
  EXPECT_NE(md.find("| b001-0002 | dishwasher | 11700 | 10797 | no |"), std::string::npos) << md;
  EXPECT_NE(md.find("| b001-0003 | dishwasher | - | 10797 | failed |"), std::string::npos) << md;

  const std::string plain = format_markdown(evaluate_results(out_, data_), false);
  EXPECT_EQ(plain.find("| paper |"), std::string::npos);
  EXPECT_NE(plain.find("| dishwasher | 5 | 3 | 20.00 | 1 | 0.000 | 12.000 | 0.000 | 0.000 |"),
            std::string::npos)
      << plain;
}

TEST_F(EvalFolder, CsvIsOneTable) {
  const std::string csv = format_csv(evaluate_results(out_, data_), true);
  std::istringstream lines(csv);
  std::string line;
  std::vector<std::string> rows;
  while (std::getline(lines, line)) rows.push_back(line);
  // header, 3 right_model rows, 3 all_videos rows, 6 video rows
  ASSERT_EQ(rows.size(), 13u) << csv;
  EXPECT_EQ(rows[0],
            "table,category,video,videos,failures,cad_accuracy,right_model,orientation_deg,"
            "location_cm,motion,motion_unit,dimension_cm,cad_id,gt_cad_id,failure,"
            "paper_cad_accuracy,paper_orientation_deg,paper_location_cm,paper_motion,"
            "paper_dimension_cm");
  EXPECT_EQ(rows[1].rfind("right_model,dishwasher,,5,3,20,1,", 0), 0u) << rows[1];
  EXPECT_EQ(rows[3].rfind("right_model,average,,6,4,", 0), 0u) << rows[3];
  EXPECT_EQ(rows[4].rfind("all_videos,dishwasher,,5,3,20,1,", 0), 0u) << rows[4];
  EXPECT_EQ(rows[9].rfind("video,dishwasher,b001-0003,1,1,0,0,,,,deg,,,10797,", 0), 0u) << rows[9];
  const auto fields = [](const std::string& row) {
    std::size_t n = 1;
    bool quoted = false;
    for (char c : row) {
      if (c == '"') quoted = !quoted;
      if (c == ',' && !quoted) ++n;
    }
    return n;
  };
  for (const std::string& row : rows) EXPECT_EQ(fields(row), 20u) << row;
}

// ---------------------------------------------------------------------------------------
// The command line
// ---------------------------------------------------------------------------------------

struct CliRun {
  int status = -1;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

CliRun hoifit_cli(const std::string& args, const fs::path& dir) {
  const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  const std::string cmd =
      std::string("'") + HOIFIT_BINARY + "' " + args + " >" + quoted(out) + " 2>" + quoted(err);
  const int raw = std::system(cmd.c_str());
  CliRun r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

TEST_F(EvalFolder, CliPrintsEachFormat) {
  const std::string base = "eval " + quoted(out_) + " --data " + quoted(data_);
  CliRun r = hoifit_cli(base, dir_.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("| dishwasher | 5 | 3 | 20.00 | 1 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("## Failures (4)"), std::string::npos);

  r = hoifit_cli(base + " --format json --compare paper", dir_.path());
  EXPECT_EQ(r.status, 0) << r.err;
  const Json doc = Json::parse(r.out);
  EXPECT_EQ(doc["per_category"]["dishwasher"]["videos"], 5);
  EXPECT_DOUBLE_EQ(doc["average"]["paper"]["dimension_cm"].get<double>(), 13.729);
  EXPECT_NE(r.err.find("4 of 6 videos failed"), std::string::npos) << r.err;

  r = hoifit_cli(base + " --format=csv", dir_.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out.rfind("table,category,video,", 0), 0u) << r.out;

  r = hoifit_cli("eval --help", dir_.path());
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("usage: hoifit eval OUT_DIR --data DATA_ROOT"), std::string::npos);
}

TEST_F(EvalFolder, CliBadArgumentsExit2WithOneLine) {
  const auto expect_bad = [&](const std::string& args, std::string_view part) {
    const CliRun r = hoifit_cli(args, dir_.path());
    EXPECT_EQ(r.status, 2) << args;
    EXPECT_TRUE(test::message_has(r.err.substr(0, r.err.find_last_not_of('\n') + 1), {part}))
        << args;
    EXPECT_TRUE(r.out.empty()) << r.out;
  };
  expect_bad("eval " + quoted(out_), "missing required option --data");
  expect_bad("eval --data " + quoted(data_), "expected one OUT_DIR");
  expect_bad("eval " + quoted(out_) + " --data " + quoted(dir_.path() / "missing"),
             "missing: no such directory");
  expect_bad("eval " + quoted(out_) + " --data " + quoted(data_) + " --format xml",
             "--format must be md, csv or json, not 'xml'");
  expect_bad("eval " + quoted(out_) + " --data " + quoted(data_) + " --compare ours",
             "--compare must be paper, not 'ours'");
  expect_bad("eval " + quoted(out_) + " --data " + quoted(data_) + " --frobnicate",
             "unknown option --frobnicate");
}

}  // namespace
}  // namespace hoifit
