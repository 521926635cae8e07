// hoifit: the evaluation of fitted results against the D3D-HOI ground truth (`hoifit eval`),
// with the paper's metrics (REFERENCE.md §6, the paper's Table 2).
//
// Per video, from OUT_DIR/<video>/result.json (result.hpp) and the video's 3d_info.txt and
// jointstate.txt (video.hpp):
//   orientation error  the geodesic angle between the fitted rotation R (FitResult::rotation)
//                      and R_gt = Rx(pitch) Ry(yaw) Rz(roll), in degrees
//   location error     |x - 100 t_gt|, the distance between the fitted translation (cm) and
//                      the annotated one (metres, times 100), in cm
//   part motion error  mean over frames of |theta_t - theta_gt,t| (signed values, difference
//                      taken before the absolute value), degrees or cm (storage_prismatic)
//   dimension error    mean over x, y, z of |size - size_gt|, in cm
//   CAD correct        the chosen CAD id equals 3d_info.txt's, as text (the part is not
//                      compared, as in the reference)
//
// Per category: the error means over the videos whose chosen CAD model is the true one (as
// the paper), and also over every evaluated video; the CAD accuracy is the share of all the
// category's videos whose chosen model is the true one (a failed video counts as wrong).
// The average row is the mean of the category rows, as the paper's: part motion over the
// categories measured in degrees only (storage_prismatic's, in cm, is left out).
//
// A video fails, and is counted and listed as a failure rather than skipped, when its
// result.json is missing or unreadable, when its ground truth is missing or malformed, or
// when result and ground truth cannot be compared (another video or category, a frame count
// or motion unit that differs, a non-finite value, a rotation that is not one). A motion
// unit differs when the fit chose a part of the other joint type than its category's (a
// model's drawer for a storage_revolute video): its motion cannot be compared, and the
// video counts as wrong even if its model is the true one (the reference's evaluate.py
// takes the unit from the CAD id and would compare degrees with centimetres). The search
// does not restrict the parts by type (the reference's does not either); the synthetic
// models never mix the two types.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hoifit/result.hpp"
#include "hoifit/video.hpp"

namespace hoifit {

using Matrix3 = std::array<std::array<double, 3>, 3>;  // row-major: m[row][column]

// ---------------------------------------------------------------------------------------
// The metrics of one video
// ---------------------------------------------------------------------------------------

// Rx(pitch) Ry(yaw) Rz(roll), the ground-truth rotation of 3d_info.txt (REFERENCE.md §2).
Matrix3 rotation_xyz(double pitch, double yaw, double roll);

// The angle of the rotation a^T b (equal to that of a b^T), in degrees in [0, 180]:
// atan2(|vee(M - M^T)| / 2, (trace M - 1) / 2), accurate near 0 and near 180 degrees, where
// acos((trace - 1) / 2) is not. For rotation matrices; anything else gives a number with no
// meaning (check with rotation_defect first).
double geodesic_angle_deg(const Matrix3& a, const Matrix3& b);

// How far `m` is from a rotation: max |(m^T m - I)_ij|, or infinity when det m <= 0 or m
// has a non-finite entry.
double rotation_defect(const Matrix3& m);

// |estimate - truth|, both in cm.
double location_error_cm(const std::array<double, 3>& estimate_cm,
                         const std::array<double, 3>& truth_cm);

// mean_t |estimate_t - truth_t|. Sizes must be equal and non-zero (else Error, Internal).
double motion_error(std::span<const double> estimate, std::span<const double> truth);

// mean over the three axes of |estimate_i - truth_i|, in cm.
double dimension_error_cm(const std::array<double, 3>& estimate_cm,
                          const std::array<double, 3>& truth_cm);

// The unit of a category's ground-truth part motion: "cm" for storage_prismatic, else "deg".
std::string_view motion_unit_of(std::string_view category);

struct GroundTruth {
  ObjectAnnotation annotation;      // 3d_info.txt
  std::vector<double> part_motion;  // jointstate.txt, degrees or cm
};

// Reads DIR/3d_info.txt and DIR/jointstate.txt; their readers' errors (BadInput) propagate.
GroundTruth read_ground_truth(const std::filesystem::path& video_dir);

struct VideoMetrics {
  bool cad_correct = false;
  double orientation_deg = 0, location_cm = 0, motion = 0, dimension_cm = 0;
};

// The metrics of `result` against `truth` for a video of `category` (whose ground-truth
// motion unit is motion_unit_of(category)). Throws Error (BadInput) with the problem, not
// prefixed by a path, when they cannot be compared: "part_motion has 25 values, but
// jointstate.txt has 26", "motion_unit is \"deg\", but storage_prismatic's part motion is
// in cm", "object.rotation is not a rotation matrix (...)", "object.translation_cm is not
// finite", ...
VideoMetrics evaluate_video(const FitResult& result, const GroundTruth& truth,
                            std::string_view category);

// ---------------------------------------------------------------------------------------
// A whole output folder
// ---------------------------------------------------------------------------------------

struct VideoEvaluation {
  std::string video, category;
  std::filesystem::path result_path;  // OUT_DIR/<video>/result.json
  std::string failure;                // why it failed ("<file>: <problem>"); empty if not
  bool failed() const { return !failure.empty(); }

  // What was read, as far as it was (empty / 0 when not).
  std::string cad_id, gt_cad_id;
  std::uint32_t part = 0, gt_part = 0;
  std::string motion_unit;  // the category's: "deg" / "cm"
  VideoMetrics metrics;     // meaningful when !failed()
  std::string settings_json;  // the result's "settings" (dumped) when it was read, else ""
  std::optional<ModelMargin> margin;  // model_margin of the result, when it was read
};

// Error means over a set of videos; nullopt when the set is empty.
struct MetricMeans {
  std::size_t videos = 0;  // how many videos (for the average row: categories' videos)
  std::optional<double> orientation_deg, location_cm, motion, dimension_cm;
};

struct CategorySummary {
  std::string category;                // a kCategories name, or "average"
  std::size_t videos = 0;              // videos found under DATA_ROOT/<category>/
  std::size_t failures = 0;            // of which failed
  std::size_t right_model = 0;         // evaluated with the right CAD model
  std::optional<double> cad_accuracy;  // percent of `videos`; nullopt when there are none
  MetricMeans right;                   // over the videos with the right model (the paper's Table 2)
  MetricMeans all;                     // over every evaluated (not failed) video
  std::string motion_unit;             // "deg" / "cm"; "deg" for the average row
};

struct Evaluation {
  std::filesystem::path out_dir, data_root;
  std::vector<VideoEvaluation> videos;      // category by category (table order), natural order
  std::vector<CategorySummary> categories;  // table order; only categories that have videos
  CategorySummary average;                  // mean of the category rows (see the top)
  // What was ignored, and the settings that differ between the results (one line each).
  std::vector<std::string> notes;
};

// The categories in the row order of the paper's Table 2: dishwasher, washingmachine,
// refrigerator, microwave, laptop, trashcan, oven, storage_revolute, storage_prismatic.
std::span<const std::string_view> table_categories();

// The per-category and average rows of a list of evaluated videos (any order; they are
// sorted into table order, category by category, videos in natural order).
Evaluation summarise(std::vector<VideoEvaluation> videos);

// One video folder of `category` against OUT_DIR/<video>/result.json, as evaluate_results
// does for each (a missing or broken result or truth is the evaluation's failure).
VideoEvaluation evaluate_video_folder(const std::filesystem::path& out_dir,
                                      const std::filesystem::path& video_dir,
                                      const std::string& category);

// One line per setting whose value is not the same in every result read (the per-video
// ones aside: window_how, focal_px, sigma_final, mask_size, device; weights one by one and
// within a category, since the config's weights are per category): each value, how many
// results have it and up to three of their videos, e.g. "the results were fitted with
// different settings: iterations 100 (2: b001-0001, b001-0002), 200 (1: b003-0001)" or
// "... weights.facing of laptop 0.25 (1: b003-0002), 0.5 (2: b003-0001, b003-0003)".
std::vector<std::string> settings_notes(const std::vector<VideoEvaluation>& videos);

// One line naming the videos whose model choice was close (ModelMargin::relative() below
// kCloseModelMargin), with the chosen and the next model and the margin, the first ten; none
// when there are none: "close model choices (...): b003-0001 chose 2002, 2003 +0.40 %".
std::vector<std::string> close_model_notes(const std::vector<VideoEvaluation>& videos);

// Evaluates every video DATA_ROOT/<category>/<video>/ (category a kCategories name; other
// folders are noted and ignored) against OUT_DIR/<video>/result.json; folders of OUT_DIR with
// a result.json but no such video are noted, and so are settings_notes and close_model_notes.
// Throws Error (BadInput)
// when OUT_DIR or DATA_ROOT is not a readable directory or DATA_ROOT has no category folder.
Evaluation evaluate_results(const std::filesystem::path& out_dir,
                            const std::filesystem::path& data_root);

// ---------------------------------------------------------------------------------------
// The paper's numbers and the reports
// ---------------------------------------------------------------------------------------

// One row of the paper's Table 2 (REFERENCE.md §6), as published; cad_accuracy where the
// paper gives one (dishwasher, storage_revolute), in percent.
struct PaperRow {
  std::string_view category;  // a kCategories name, or "average"
  double orientation_deg, location_cm, motion, dimension_cm;
  std::optional<double> cad_accuracy;
};
std::span<const PaperRow> paper_table();
const PaperRow* paper_row(std::string_view category);  // nullptr when it has none

// The reports `hoifit eval` prints (see src/eval/eval_report.cpp for the layouts).
// compare_paper puts the paper's numbers beside the right-model errors.
std::string format_markdown(const Evaluation& evaluation, bool compare_paper);
std::string format_csv(const Evaluation& evaluation, bool compare_paper);
// {"per_category": {CATEGORY: {"videos", "failures", "cad_accuracy", "orientation_deg",
//  "location_cm", "motion", "motion_unit", "dimension_cm", "right_model_videos",
//  "all_videos": {"videos", "orientation_deg", "location_cm", "motion", "dimension_cm"}
//  [, "paper": {...}]}}, "average": {same keys}, "per_video": {VIDEO: {...}},
//  "failures": [{"video", "category", "reason"}], "notes": [...], "averaging": "..."}
// Error means are over the right-model videos; "all_videos" over every evaluated one.
nlohmann::ordered_json evaluation_json(const Evaluation& evaluation, bool compare_paper);

}  // namespace hoifit
