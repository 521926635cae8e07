// The reports of `hoifit eval` (eval.hpp): Markdown tables in the layout of the paper's
// Table 2, one CSV table, and JSON.
//
// Markdown: a summary line; the errors over the right-model videos (the paper's table: one
// row per category in the paper's order, then the average row), with the paper's numbers
// beside them under --compare paper; the errors over all evaluated videos; what the rows
// mean; the failures; notes; one row per video.
//
// CSV: one header, then rows whose first column says what they are: "right_model" (a
// category or the average, errors over the right-model videos), "all_videos" (errors over
// every evaluated video) and "video" (one video; failures=1 and the reason when it failed).
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "hoifit/eval.hpp"

namespace hoifit {

namespace {

using Json = nlohmann::ordered_json;

constexpr const char* kNone = "-";

std::string fixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

std::string fixed(const std::optional<double>& value, int decimals) {
  return value ? fixed(*value, decimals) : kNone;
}

// A motion value in the table: prismatic ones carry their unit, as in the paper.
std::string motion_text(const std::optional<double>& value, const std::string& unit) {
  if (!value) return kNone;
  return fixed(*value, 3) + (unit == "cm" ? " cm" : "");
}

// Text for a Markdown table cell: '|' escaped, line breaks as spaces.
std::string cell(std::string text) {
  std::string out;
  for (char c : text) {
    if (c == '|') {
      out += "\\|";
    } else if (c == '\n' || c == '\r') {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out;
}

std::string md_row(const std::vector<std::string>& cells) {
  std::string line = "|";
  for (const std::string& c : cells) line += " " + cell(c) + " |";
  return line + "\n";
}

// The header row and the alignment row: the first `text_columns` columns left-aligned, the
// others (numbers) right-aligned.
std::string md_header(const std::vector<std::string>& cells, std::size_t text_columns = 1) {
  std::string line = md_row(cells) + "|";
  for (std::size_t i = 0; i < cells.size(); ++i) line += i < text_columns ? "---|" : "--:|";
  return line + "\n";
}

std::string count_of(std::size_t n, const char* noun) {
  return std::to_string(n) + " " + noun + (n == 1 ? "" : "s");
}

// The mean of the paper's nine category rows for one metric (to tell its printed average
// row from the rows' mean).
double paper_rows_mean(double PaperRow::*metric) {
  double sum = 0;
  int n = 0;
  for (const PaperRow& row : paper_table()) {
    if (row.category == "average") continue;
    sum += row.*metric;
    ++n;
  }
  return sum / n;
}

// ---------------------------------------------------------------------------------------
// Markdown
// ---------------------------------------------------------------------------------------

std::string right_model_table(const Evaluation& e, bool compare) {
  std::vector<std::string> header = {"category", "videos", "failed", "CAD acc. (%)"};
  if (compare) header.push_back("paper");
  header.insert(header.end(), {"right model", "orient. (deg)"});
  if (compare) header.push_back("paper");
  header.push_back("location (cm)");
  if (compare) header.push_back("paper");
  header.push_back("motion (deg/cm)");
  if (compare) header.push_back("paper");
  header.push_back("dimension (cm)");
  if (compare) header.push_back("paper");

  std::string out = md_header(header);
  const auto row = [&](const CategorySummary& s) {
    const PaperRow* paper = compare ? paper_row(s.category) : nullptr;
    const auto paper_cell = [&](double PaperRow::*metric) {
      return paper ? fixed(paper->*metric, 3) : std::string(kNone);
    };
    std::vector<std::string> cells = {s.category, std::to_string(s.videos),
                                      std::to_string(s.failures), fixed(s.cad_accuracy, 2)};
    if (compare) cells.push_back(paper ? fixed(paper->cad_accuracy, 2) : kNone);
    cells.push_back(std::to_string(s.right_model));
    cells.push_back(fixed(s.right.orientation_deg, 3));
    if (compare) cells.push_back(paper_cell(&PaperRow::orientation_deg));
    cells.push_back(fixed(s.right.location_cm, 3));
    if (compare) cells.push_back(paper_cell(&PaperRow::location_cm));
    cells.push_back(motion_text(s.right.motion, s.motion_unit));
    if (compare) {
      cells.push_back(paper ? motion_text(paper->motion, s.motion_unit) : kNone);
    }
    cells.push_back(fixed(s.right.dimension_cm, 3));
    if (compare) cells.push_back(paper_cell(&PaperRow::dimension_cm));
    out += md_row(cells);
  };
  for (const CategorySummary& s : e.categories) row(s);
  row(e.average);
  return out;
}

std::string all_videos_table(const Evaluation& e) {
  std::string out = md_header({"category", "evaluated", "right model", "orient. (deg)",
                               "location (cm)", "motion (deg/cm)", "dimension (cm)"});
  const auto row = [&](const CategorySummary& s) {
    out += md_row({s.category, std::to_string(s.all.videos), std::to_string(s.right_model),
                   fixed(s.all.orientation_deg, 3), fixed(s.all.location_cm, 3),
                   motion_text(s.all.motion, s.motion_unit), fixed(s.all.dimension_cm, 3)});
  };
  for (const CategorySummary& s : e.categories) row(s);
  row(e.average);
  return out;
}

std::string per_video_table(const Evaluation& e) {
  std::string out = md_header({"video", "category", "CAD chosen", "CAD true", "right",
                               "orient. (deg)", "location (cm)", "motion", "dimension (cm)"},
                              5);
  for (const VideoEvaluation& v : e.videos) {
    const auto text = [](const std::string& s) { return s.empty() ? std::string(kNone) : s; };
    if (v.failed()) {
      out += md_row({v.video, v.category, text(v.cad_id), text(v.gt_cad_id), "failed", kNone, kNone,
                     kNone, kNone});
      continue;
    }
    const VideoMetrics& m = v.metrics;
    out +=
        md_row({v.video, v.category, text(v.cad_id), text(v.gt_cad_id),
                m.cad_correct ? "yes" : "no", fixed(m.orientation_deg, 3), fixed(m.location_cm, 3),
                fixed(m.motion, 3) + " " + v.motion_unit, fixed(m.dimension_cm, 3)});
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// CSV
// ---------------------------------------------------------------------------------------

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string csv_number(const std::optional<double>& value) {
  if (!value) return "";
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", *value);
  return text;
}

std::string csv_line(const std::vector<std::string>& fields) {
  std::string line;
  for (std::size_t i = 0; i < fields.size(); ++i) line += (i ? "," : "") + csv_field(fields[i]);
  return line + "\n";
}

// ---------------------------------------------------------------------------------------
// JSON
// ---------------------------------------------------------------------------------------

Json optional_number(const std::optional<double>& value) {
  return value && std::isfinite(*value) ? Json(*value) : Json();
}

Json optional_text(const std::string& text) { return text.empty() ? Json() : Json(text); }

Json paper_json(const PaperRow& row, const std::string& motion_unit) {
  return {{"cad_accuracy", optional_number(row.cad_accuracy)},
          {"orientation_deg", row.orientation_deg},
          {"location_cm", row.location_cm},
          {"motion", row.motion},
          {"motion_unit", motion_unit},
          {"dimension_cm", row.dimension_cm}};
}

Json summary_json(const CategorySummary& s, bool compare) {
  Json out = {{"videos", s.videos},
              {"failures", s.failures},
              {"cad_accuracy", optional_number(s.cad_accuracy)},
              {"orientation_deg", optional_number(s.right.orientation_deg)},
              {"location_cm", optional_number(s.right.location_cm)},
              {"motion", optional_number(s.right.motion)},
              {"motion_unit", s.motion_unit},
              {"dimension_cm", optional_number(s.right.dimension_cm)},
              {"right_model_videos", s.right_model},
              {"all_videos",
               {{"videos", s.all.videos},
                {"orientation_deg", optional_number(s.all.orientation_deg)},
                {"location_cm", optional_number(s.all.location_cm)},
                {"motion", optional_number(s.all.motion)},
                {"dimension_cm", optional_number(s.all.dimension_cm)}}}};
  if (compare) {
    const PaperRow* paper = paper_row(s.category);
    out["paper"] = paper ? paper_json(*paper, s.motion_unit) : Json();
  }
  return out;
}

constexpr const char* kAveraging =
    "per category, orientation_deg, location_cm, motion and dimension_cm are means over the "
    "videos whose chosen CAD model is the true one (as the paper's Table 2), all_videos the "
    "same over every evaluated video; cad_accuracy is the percentage of all the category's "
    "videos (failures count as wrong); average is the mean of the category rows, its motion "
    "over the categories in degrees only (storage_prismatic's is in cm)";

}  // namespace

std::string format_markdown(const Evaluation& e, bool compare) {
  std::size_t failures = 0, right = 0;
  for (const VideoEvaluation& v : e.videos) {
    if (v.failed()) {
      ++failures;
    } else if (v.metrics.cad_correct) {
      ++right;
    }
  }
  const std::size_t n = e.videos.size();
  std::string out = "# hoifit eval\n\n";
  out += "Results `" + e.out_dir.string() + "`, ground truth `" + e.data_root.string() +
         "`: " + count_of(n, "video") + " in " + std::to_string(e.categories.size()) +
         (e.categories.size() == 1 ? " category" : " categories") + ", " +
         std::to_string(n - failures) + " evaluated, " + std::to_string(failures) +
         " failed; the chosen CAD model is the true one in " + std::to_string(right) +
         (n > 0 ? " (" + fixed(100.0 * double(right) / double(n), 2) + "% of all videos)" : "") +
         ".\n\n";

  out += "## Errors over the videos with the right CAD model (as the paper's Table 2)\n\n";
  out += right_model_table(e, compare) + "\n";
  out += "## Errors over all evaluated videos (right or wrong CAD model)\n\n";
  out += all_videos_table(e) + "\n";

  out +=
      "- Orientation: geodesic angle between the fitted and the true rotation; location: "
      "distance between the fitted and the true object centre; motion: mean over frames "
      "of the absolute part motion error, degrees (cm for storage_prismatic); dimension: "
      "mean over x, y, z of the absolute size error.\n";
  out +=
      "- CAD acc.: share of all the category's videos whose chosen CAD model is the one "
      "in 3d_info.txt (a failed video counts as wrong); right model: how many videos the "
      "errors of the first table are over.\n";
  out +=
      "- average: the mean of the category rows above, as the paper's; its motion is over "
      "the categories in degrees only (storage_prismatic's is in cm).\n";
  if (compare) {
    out +=
        "- paper: D3D-HOI Table 2 as published (fitted with the true CAD model given); its "
        "CAD accuracies are from its CAD-model search, reported for dishwasher and "
        "storage_revolute only. Its average row is printed as published; the means of its "
        "nine rows are " +
        fixed(paper_rows_mean(&PaperRow::orientation_deg), 3) + " deg, " +
        fixed(paper_rows_mean(&PaperRow::location_cm), 3) + " cm and " +
        fixed(paper_rows_mean(&PaperRow::dimension_cm), 3) +
        " cm (its 13.729 cm dimension average is the nine rows' sum over 8).\n";
  }

  out += "\n## Failures (" + std::to_string(failures) + ")\n\n";
  if (failures == 0) out += "None.\n";
  for (const VideoEvaluation& v : e.videos) {
    if (v.failed()) out += "- " + v.video + " (" + v.category + "): " + v.failure + "\n";
  }
  if (!e.notes.empty()) {
    out += "\n## Notes\n\n";
    for (const std::string& note : e.notes) out += "- " + note + "\n";
  }
  if (!e.videos.empty()) out += "\n## Per video\n\n" + per_video_table(e);
  return out;
}

std::string format_csv(const Evaluation& e, bool compare) {
  std::vector<std::string> header = {
      "table",        "category",     "video",           "videos",      "failures",
      "cad_accuracy", "right_model",  "orientation_deg", "location_cm", "motion",
      "motion_unit",  "dimension_cm", "cad_id",          "gt_cad_id",   "failure"};
  if (compare) {
    header.insert(header.end(), {"paper_cad_accuracy", "paper_orientation_deg", "paper_location_cm",
                                 "paper_motion", "paper_dimension_cm"});
  }
  std::string out = csv_line(header);
  const auto summary_rows = [&](const char* table, MetricMeans CategorySummary::*which,
                                bool with_paper) {
    const auto row = [&](const CategorySummary& s) {
      const MetricMeans& m = s.*which;
      std::vector<std::string> fields = {table,
                                         s.category,
                                         "",
                                         std::to_string(s.videos),
                                         std::to_string(s.failures),
                                         csv_number(s.cad_accuracy),
                                         std::to_string(s.right_model),
                                         csv_number(m.orientation_deg),
                                         csv_number(m.location_cm),
                                         csv_number(m.motion),
                                         s.motion_unit,
                                         csv_number(m.dimension_cm),
                                         "",
                                         "",
                                         ""};
      if (compare) {
        const PaperRow* paper = with_paper ? paper_row(s.category) : nullptr;
        if (paper) {
          fields.insert(fields.end(),
                        {csv_number(paper->cad_accuracy), csv_number(paper->orientation_deg),
                         csv_number(paper->location_cm), csv_number(paper->motion),
                         csv_number(paper->dimension_cm)});
        } else {
          fields.insert(fields.end(), 5, "");
        }
      }
      out += csv_line(fields);
    };
    for (const CategorySummary& s : e.categories) row(s);
    row(e.average);
  };
  summary_rows("right_model", &CategorySummary::right, true);
  summary_rows("all_videos", &CategorySummary::all, false);
  for (const VideoEvaluation& v : e.videos) {
    const bool ok = !v.failed();
    const auto metric = [&](double value) { return ok ? csv_number(value) : std::string(); };
    std::vector<std::string> fields = {"video",
                                       v.category,
                                       v.video,
                                       "1",
                                       ok ? "0" : "1",
                                       ok && v.metrics.cad_correct ? "100" : "0",
                                       ok && v.metrics.cad_correct ? "1" : "0",
                                       metric(v.metrics.orientation_deg),
                                       metric(v.metrics.location_cm),
                                       metric(v.metrics.motion),
                                       v.motion_unit,
                                       metric(v.metrics.dimension_cm),
                                       v.cad_id,
                                       v.gt_cad_id,
                                       v.failure};
    if (compare) fields.insert(fields.end(), 5, "");
    out += csv_line(fields);
  }
  return out;
}

Json evaluation_json(const Evaluation& e, bool compare) {
  Json per_category = Json::object();
  for (const CategorySummary& s : e.categories) per_category[s.category] = summary_json(s, compare);

  Json per_video = Json::object();
  Json failures = Json::array();
  for (const VideoEvaluation& v : e.videos) {
    const bool ok = !v.failed();
    const auto metric = [&](double value) { return ok ? Json(value) : Json(); };
    Json entry = {{"category", v.category},
                  {"result", v.result_path.string()},
                  {"failed", !ok},
                  {"failure", optional_text(v.failure)},
                  {"cad_id", optional_text(v.cad_id)},
                  {"gt_cad_id", optional_text(v.gt_cad_id)},
                  {"cad_correct", ok ? Json(v.metrics.cad_correct) : Json()},
                  {"part", v.cad_id.empty() ? Json() : Json(v.part)},
                  {"gt_part", v.gt_cad_id.empty() ? Json() : Json(v.gt_part)},
                  {"orientation_deg", metric(v.metrics.orientation_deg)},
                  {"location_cm", metric(v.metrics.location_cm)},
                  {"motion", metric(v.metrics.motion)},
                  {"motion_unit", v.motion_unit},
                  {"dimension_cm", metric(v.metrics.dimension_cm)}};
    // How close the model choice was (null: one model, or the result not read).
    entry["model_margin"] = v.margin ? Json{{"by", v.margin->by},
                                            {"chosen", v.margin->chosen},
                                            {"next_cad_id", v.margin->next_cad_id},
                                            {"next", v.margin->next},
                                            {"relative", v.margin->relative()}}
                                     : Json();
    // Video names are unique within a category; one under two categories gets both keys.
    const std::string key = per_video.contains(v.video) ? v.category + "/" + v.video : v.video;
    per_video[key] = std::move(entry);
    if (!ok)
      failures.push_back({{"video", v.video}, {"category", v.category}, {"reason", v.failure}});
  }

  return {{"out_dir", e.out_dir.string()},
          {"data_root", e.data_root.string()},
          {"averaging", kAveraging},
          {"per_category", std::move(per_category)},
          {"average", summary_json(e.average, compare)},
          {"per_video", std::move(per_video)},
          {"failures", std::move(failures)},
          {"notes", e.notes}};
}

}  // namespace hoifit
