// The evaluation's metrics and the walk over OUT_DIR and DATA_ROOT (see eval.hpp). The
// reports are in eval_report.cpp.
#include "hoifit/eval.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <system_error>
#include <utility>

#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"

namespace hoifit {

namespace fs = std::filesystem;

namespace {

// How far from orthonormal a fitted rotation may be (max |R^T R - I|). The optimiser builds
// R from the 6D representation, orthonormal to rounding; 1e-3 also admits a matrix written
// in single precision, and moves the angle by well under 0.1 degree.
constexpr double kRotationTolerance = 1e-3;

constexpr std::array<std::string_view, 9> kTableCategories = {
    "dishwasher", "washingmachine", "refrigerator",     "microwave",        "laptop",
    "trashcan",   "oven",           "storage_revolute", "storage_prismatic"};

// The paper's Table 2 (REFERENCE.md §6), with the CAD accuracies of its CAD-model analysis.
constexpr std::array<PaperRow, 10> kPaperTable = {{
    {"dishwasher", 10.134, 20.941, 12.158, 12.287, 90.91},
    {"washingmachine", 19.791, 28.673, 19.634, 12.243, std::nullopt},
    {"refrigerator", 11.301, 31.390, 13.343, 11.013, std::nullopt},
    {"microwave", 22.504, 18.901, 14.560, 10.991, std::nullopt},
    {"laptop", 29.379, 29.535, 23.530, 8.469, std::nullopt},
    {"trashcan", 30.738, 83.530, 14.890, 20.969, std::nullopt},
    {"oven", 7.059, 14.644, 14.273, 12.788, std::nullopt},
    {"storage_revolute", 12.036, 16.542, 17.486, 6.860, 71.43},
    {"storage_prismatic", 19.252, 23.785, 3.402, 14.210, std::nullopt},
    {"average", 18.021, 29.782, 16.234, 13.729, std::nullopt},
}};

std::string format_g(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", value);
  return text;
}

bool all_finite(std::span<const double> values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

// Position of a category in the table (unknown ones after the nine).
std::size_t table_index(std::string_view category) {
  const auto it = std::find(kTableCategories.begin(), kTableCategories.end(), category);
  return std::size_t(it - kTableCategories.begin());
}

// Accumulates one metric's values.
struct Mean {
  double sum = 0;
  std::size_t count = 0;
  void add(double v) {
    sum += v;
    ++count;
  }
  std::optional<double> value() const {
    return count > 0 ? std::optional<double>(sum / double(count)) : std::nullopt;
  }
};

struct MeansBuilder {
  std::size_t videos = 0;
  Mean orientation, location, motion, dimension;
  void add(const VideoMetrics& m) {
    ++videos;
    orientation.add(m.orientation_deg);
    location.add(m.location_cm);
    motion.add(m.motion);
    dimension.add(m.dimension_cm);
  }
  MetricMeans means() const {
    return {videos, orientation.value(), location.value(), motion.value(), dimension.value()};
  }
};

CategorySummary summarise_category(const std::string& category,
                                   std::span<const VideoEvaluation> videos) {
  CategorySummary s;
  s.category = category;
  s.motion_unit = std::string(motion_unit_of(category));
  s.videos = videos.size();
  MeansBuilder right, all;
  for (const VideoEvaluation& v : videos) {
    if (v.failed()) {
      ++s.failures;
      continue;
    }
    all.add(v.metrics);
    if (v.metrics.cad_correct) {
      ++s.right_model;
      right.add(v.metrics);
    }
  }
  if (s.videos > 0) s.cad_accuracy = 100.0 * double(s.right_model) / double(s.videos);
  s.right = right.means();
  s.all = all.means();
  return s;
}

// The mean of the category rows' means; part motion only over the categories in degrees.
MetricMeans mean_of_rows(const std::vector<CategorySummary>& rows,
                         MetricMeans CategorySummary::*which) {
  MetricMeans out;
  Mean orientation, location, motion, dimension;
  const auto add = [](Mean& mean, const std::optional<double>& v) {
    if (v) mean.add(*v);
  };
  for (const CategorySummary& row : rows) {
    const MetricMeans& m = row.*which;
    out.videos += m.videos;
    add(orientation, m.orientation_deg);
    add(location, m.location_cm);
    if (row.motion_unit == "deg") add(motion, m.motion);
    add(dimension, m.dimension_cm);
  }
  out.orientation_deg = orientation.value();
  out.location_cm = location.value();
  out.motion = motion.value();
  out.dimension_cm = dimension.value();
  return out;
}

VideoEvaluation evaluate_one(const fs::path& out_dir, const fs::path& video_dir,
                             const std::string& category) {
  VideoEvaluation ev;
  ev.video = video_dir.filename().string();
  ev.category = category;
  ev.motion_unit = std::string(motion_unit_of(category));
  ev.result_path = out_dir / ev.video / "result.json";

  std::optional<FitResult> result;
  std::optional<GroundTruth> truth;
  std::string result_error, truth_error;
  const std::string label = ev.result_path.string() + ": ";
  try {
    result = read_result(ev.result_path);
    ev.cad_id = result->cad_id;
    ev.part = result->part;
    if (result->video != ev.video) {
      result_error = label + "the result is for video " + quote_excerpt(result->video) + ", not '" +
                     ev.video + "'";
    } else if (!result->category.empty() && result->category != category) {
      result_error = label + "the result is for category " + quote_excerpt(result->category) +
                     ", but the video is under " + category + "/";
    } else {
      // Only a result of this video counts towards settings_notes (not another's copy).
      ev.settings_json = result->settings_json;
      ev.margin = model_margin(*result);
    }
  } catch (const Error& e) {
    result_error = e.what();
  }
  try {
    truth = read_ground_truth(video_dir);
    ev.gt_cad_id = truth->annotation.cad_model_id;
    ev.gt_part = truth->annotation.part_id;
  } catch (const Error& e) {
    truth_error = e.what();
  }
  // The result's own problem first: it is what a failure list is mostly about.
  if (!result_error.empty()) {
    ev.failure = result_error;
    return ev;
  }
  if (!truth_error.empty()) {
    ev.failure = truth_error;
    return ev;
  }
  try {
    ev.metrics = evaluate_video(*result, *truth, category);
  } catch (const Error& e) {
    ev.failure = label + e.what();
  }
  return ev;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Metrics
// ---------------------------------------------------------------------------------------

Matrix3 rotation_xyz(double pitch, double yaw, double roll) {
  const double cx = std::cos(pitch), sx = std::sin(pitch);
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  const double cz = std::cos(roll), sz = std::sin(roll);
  // Rx Ry Rz written out.
  return {{{cy * cz, -cy * sz, sy},
           {sx * sy * cz + cx * sz, -sx * sy * sz + cx * cz, -sx * cy},
           {-cx * sy * cz + sx * sz, cx * sy * sz + sx * cz, cx * cy}}};
}

double geodesic_angle_deg(const Matrix3& a, const Matrix3& b) {
  Matrix3 m{};  // a^T b
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) m[i][j] += a[k][i] * b[k][j];
  const double s = 0.5 * std::hypot(m[2][1] - m[1][2], m[0][2] - m[2][0], m[1][0] - m[0][1]);
  const double c = 0.5 * (m[0][0] + m[1][1] + m[2][2] - 1.0);
  return std::atan2(s, c) * 180.0 / std::numbers::pi;
}

double rotation_defect(const Matrix3& m) {
  for (const auto& row : m)
    if (!all_finite(row)) return std::numeric_limits<double>::infinity();
  const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                     m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                     m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  if (!(det > 0)) return std::numeric_limits<double>::infinity();
  double defect = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double dot = 0;  // (m^T m)_ij: columns i and j
      for (int k = 0; k < 3; ++k) dot += m[k][i] * m[k][j];
      defect = std::max(defect, std::abs(dot - (i == j ? 1.0 : 0.0)));
    }
  return defect;
}

double location_error_cm(const std::array<double, 3>& estimate_cm,
                         const std::array<double, 3>& truth_cm) {
  return std::hypot(estimate_cm[0] - truth_cm[0], estimate_cm[1] - truth_cm[1],
                    estimate_cm[2] - truth_cm[2]);
}

double motion_error(std::span<const double> estimate, std::span<const double> truth) {
  if (estimate.size() != truth.size() || estimate.empty()) {
    throw internal_error("motion_error: " + std::to_string(estimate.size()) + " estimates for " +
                         std::to_string(truth.size()) + " ground-truth values");
  }
  double sum = 0;
  for (std::size_t t = 0; t < estimate.size(); ++t) sum += std::abs(estimate[t] - truth[t]);
  return sum / double(estimate.size());
}

double dimension_error_cm(const std::array<double, 3>& estimate_cm,
                          const std::array<double, 3>& truth_cm) {
  return (std::abs(estimate_cm[0] - truth_cm[0]) + std::abs(estimate_cm[1] - truth_cm[1]) +
          std::abs(estimate_cm[2] - truth_cm[2])) /
         3.0;
}

std::string_view motion_unit_of(std::string_view category) {
  return category == "storage_prismatic" ? "cm" : "deg";
}

GroundTruth read_ground_truth(const fs::path& video_dir) {
  GroundTruth truth;
  truth.annotation = read_3d_info(video_dir / "3d_info.txt");
  truth.part_motion = read_jointstate(video_dir / "jointstate.txt");
  return truth;
}

VideoMetrics evaluate_video(const FitResult& result, const GroundTruth& truth,
                            std::string_view category) {
  const std::string_view unit = motion_unit_of(category);
  if (result.motion_unit != unit) {
    throw bad_input("motion_unit is \"" + result.motion_unit + "\", but " + std::string(category) +
                    "'s part motion is in " + std::string(unit));
  }
  if (result.part_motion.size() != truth.part_motion.size()) {
    throw bad_input("part_motion has " + std::to_string(result.part_motion.size()) +
                    " values, but jointstate.txt has " + std::to_string(truth.part_motion.size()));
  }
  if (!all_finite(result.part_motion)) throw bad_input("part_motion is not finite");
  if (!all_finite(result.translation_cm)) throw bad_input("object.translation_cm is not finite");
  if (!all_finite(result.dimensions_cm)) throw bad_input("object.dimensions_cm is not finite");
  const double defect = rotation_defect(result.rotation);
  if (!(defect <= kRotationTolerance)) {
    throw bad_input("object.rotation is not a rotation matrix (" +
                    (std::isinf(defect) ? std::string("not finite, or det <= 0")
                                        : "max |R^T R - I| = " + format_g(defect)) +
                    ")");
  }

  const ObjectAnnotation& gt = truth.annotation;
  VideoMetrics m;
  m.cad_correct = result.cad_id == gt.cad_model_id;
  m.orientation_deg = geodesic_angle_deg(rotation_xyz(gt.pitch, gt.yaw, gt.roll), result.rotation);
  const std::array<double, 3> gt_centre_cm = {
      100.0 * gt.translation_m[0], 100.0 * gt.translation_m[1], 100.0 * gt.translation_m[2]};
  m.location_cm = location_error_cm(result.translation_cm, gt_centre_cm);
  m.motion = motion_error(result.part_motion, truth.part_motion);
  m.dimension_cm = dimension_error_cm(result.dimensions_cm, gt.dimensions_cm);
  return m;
}

// ---------------------------------------------------------------------------------------
// Folders and summaries
// ---------------------------------------------------------------------------------------

std::span<const std::string_view> table_categories() { return kTableCategories; }

Evaluation summarise(std::vector<VideoEvaluation> videos) {
  std::stable_sort(videos.begin(), videos.end(),
                   [](const VideoEvaluation& a, const VideoEvaluation& b) {
                     const std::size_t ia = table_index(a.category), ib = table_index(b.category);
                     if (ia != ib) return ia < ib;
                     if (a.category != b.category) return a.category < b.category;
                     return natural_less(a.video, b.video);
                   });
  Evaluation out;
  for (std::size_t begin = 0; begin < videos.size();) {
    std::size_t end = begin;
    while (end < videos.size() && videos[end].category == videos[begin].category) ++end;
    out.categories.push_back(
        summarise_category(videos[begin].category,
                           std::span<const VideoEvaluation>(videos).subspan(begin, end - begin)));
    begin = end;
  }

  CategorySummary& avg = out.average;
  avg.category = "average";
  avg.motion_unit = "deg";
  Mean accuracy;
  for (const CategorySummary& row : out.categories) {
    avg.videos += row.videos;
    avg.failures += row.failures;
    avg.right_model += row.right_model;
    if (row.cad_accuracy) accuracy.add(*row.cad_accuracy);
  }
  avg.cad_accuracy = accuracy.value();
  avg.right = mean_of_rows(out.categories, &CategorySummary::right);
  avg.all = mean_of_rows(out.categories, &CategorySummary::all);
  out.videos = std::move(videos);
  return out;
}

std::vector<std::string> settings_notes(const std::vector<VideoEvaluation>& videos) {
  // Decided per video (mask_size: the video's own unless mask_size_requested), or by the
  // device's name.
  static const std::set<std::string> kPerVideo = {"window_how", "focal_px", "sigma_final",
                                                  "mask_size", "device"};
  // setting -> value (dumped; "absent") -> the videos with it, in the videos' order.
  std::map<std::string, std::map<std::string, std::vector<std::string>>> values;
  std::vector<std::map<std::string, std::string>> read;
  std::vector<const VideoEvaluation*> owners;
  for (const VideoEvaluation& v : videos) {
    if (v.settings_json.empty()) continue;
    const auto settings = flat_settings(v.settings_json);
    if (!settings) continue;
    std::map<std::string, std::string> flat;
    for (const auto& [key, value] : *settings) {
      if (kPerVideo.count(key)) continue;
      // Weights are per category (the config's sections): compared within one.
      flat[key.rfind("weights.", 0) == 0 ? key + " of " + v.category : key] = value;
    }
    read.push_back(std::move(flat));
    owners.push_back(&v);
  }
  for (const auto& flat : read)
    for (const auto& [key, value] : flat) values[key];
  for (std::size_t i = 0; i < read.size(); ++i)
    for (auto& [key, by_value] : values) {
      // A category's weights against that category's results only.
      const std::string of = " of " + owners[i]->category;
      if (key.rfind("weights.", 0) == 0 && !key.ends_with(of)) continue;
      const auto it = read[i].find(key);
      by_value[it == read[i].end() ? "absent" : it->second].push_back(owners[i]->video);
    }
  std::vector<std::string> notes;
  for (const auto& [key, by_value] : values) {
    if (by_value.size() < 2) continue;
    std::string line = "the results were fitted with different settings: " + key;
    bool first = true;
    for (const auto& [value, names] : by_value) {
      line += std::string(first ? " " : ", ") + value + " (" + std::to_string(names.size()) + ": ";
      for (std::size_t n = 0; n < names.size() && n < 3; ++n)
        line += (n > 0 ? ", " : "") + names[n];
      line += std::string(names.size() > 3 ? ", ..." : "") + ")";
      first = false;
    }
    notes.push_back(line);
  }
  return notes;
}

std::vector<std::string> close_model_notes(const std::vector<VideoEvaluation>& videos) {
  std::vector<std::string> listed;
  for (const VideoEvaluation& v : videos) {
    if (!v.margin || !v.margin->close()) continue;
    char margin[32];
    std::snprintf(margin, sizeof margin, "%+.2f %%", 100.0 * v.margin->relative());
    listed.push_back(v.video + " chose " + v.cad_id + ", " + v.margin->next_cad_id + " " + margin);
  }
  if (listed.empty()) return {};
  char threshold[16];
  std::snprintf(threshold, sizeof threshold, "%.0f %%", 100.0 * kCloseModelMargin);
  std::string line = "close model choices (" + std::to_string(listed.size()) +
                     "; the next model within " + threshold +
                     " by the fit's selection, a choice that rounding or a small change of the "
                     "inputs may turn): ";
  for (std::size_t i = 0; i < listed.size() && i < 10; ++i) line += (i > 0 ? "; " : "") + listed[i];
  if (listed.size() > 10) line += "; " + std::to_string(listed.size() - 10) + " more";
  return {line};
}

VideoEvaluation evaluate_video_folder(const fs::path& out_dir, const fs::path& video_dir,
                                      const std::string& category) {
  return evaluate_one(out_dir, video_dir, category);
}

Evaluation evaluate_results(const fs::path& out_dir, const fs::path& data_root) {
  require_directory(out_dir);
  std::vector<std::string> notes;
  std::map<std::size_t, fs::path> category_dirs;  // by table position
  for (const fs::path& dir : list_directories(data_root)) {
    const std::string name = dir.filename().string();
    if (is_known_category(name)) {
      category_dirs[table_index(name)] = dir;
    } else {
      notes.push_back(dir.string() + ": not a category folder (ignored)");
    }
  }
  if (category_dirs.empty()) {
    std::string names;
    for (std::string_view c : kTableCategories)
      names += (names.empty() ? "" : ", ") + std::string(c);
    throw bad_input(data_root.string() +
                    ": no category folder (expected DATA_ROOT/<category>/<video>/ with a "
                    "category among " +
                    names + ")");
  }

  std::vector<VideoEvaluation> videos;
  std::set<std::string> names;
  for (const auto& [index, dir] : category_dirs) {
    const std::string category(kTableCategories[index]);
    for (const fs::path& video_dir : list_directories(dir)) {
      videos.push_back(evaluate_one(out_dir, video_dir, category));
      if (!names.insert(videos.back().video).second) {
        notes.push_back(video_dir.string() +
                        ": a video of this name is under another category "
                        "too; both are compared with " +
                        videos.back().result_path.string());
      }
    }
  }
  for (const fs::path& dir : list_directories(out_dir)) {
    const std::string name = dir.filename().string();
    std::error_code ec;
    if (!names.count(name) && fs::exists(dir / "result.json", ec)) {
      notes.push_back((dir / "result.json").string() + ": no video '" + name + "' under " +
                      data_root.string() + " (not evaluated)");
    }
  }

  for (std::string& note : settings_notes(videos)) notes.push_back(std::move(note));
  for (std::string& note : close_model_notes(videos)) notes.push_back(std::move(note));
  Evaluation evaluation = summarise(std::move(videos));
  evaluation.out_dir = out_dir;
  evaluation.data_root = data_root;
  evaluation.notes = std::move(notes);
  return evaluation;
}

// ---------------------------------------------------------------------------------------
// The paper
// ---------------------------------------------------------------------------------------

std::span<const PaperRow> paper_table() { return kPaperTable; }

const PaperRow* paper_row(std::string_view category) {
  for (const PaperRow& row : kPaperTable)
    if (row.category == category) return &row;
  return nullptr;
}

}  // namespace hoifit
