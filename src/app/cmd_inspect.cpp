// `hoifit inspect VIDEO_DIR [--cad CAD_ROOT]`: what a D3D-HOI video folder holds and every
// problem in it (video.hpp); with --cad, also the category's CAD models (cad.hpp). Exits 0
// when the video is usable, 2 when it is not.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "hoifit/body.hpp"
#include "hoifit/cad.hpp"
#include "hoifit/energy.hpp"
#include "hoifit/error.hpp"
#include "hoifit/search.hpp"
#include "hoifit/video.hpp"

namespace hoifit::app {

namespace {

const char* kHelp = R"(usage: hoifit inspect VIDEO_DIR [--cad CAD_ROOT]
Reads a D3D-HOI video folder (3d_info.txt, jointstate.txt, body.json, frames/, gt_mask/,
smplv2d/, smplmesh/, joints3d/) and prints what it found (frames, resolution, masks, frames
with and without a human, focal length, ground truth, body layout) and every problem; for a
usable video also the interaction window `hoifit fit --window auto` infers (0-based frames,
as result.json's) and, with jointstate.txt, the reference's window (--window gt) and their
overlap. With --cad, also lists the models of the video's category under
CAD_ROOT/<category>/ and checks that the ground-truth model is among them. Exit status 0:
usable; 2: not usable.
)";

constexpr std::size_t kMaxListedFrames = 10;

std::string fmt(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// "1 error", "2 errors".
std::string count_of(std::size_t n, const char* noun) {
  return std::to_string(n) + " " + noun + (n == 1 ? "" : "s");
}

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

void row(const char* label, const std::string& text) {
  std::printf("%-13s %s\n", label, text.c_str());
}

std::string frames_text(const Video& v) {
  if (v.frames.empty()) return "none";
  std::string text = std::to_string(v.frame_count());
  if (v.width > 0) text += ", " + size_text(v.width, v.height);
  text += " (" + v.frames.front().image.filename().string() + " .. " +
          v.frames.back().image.filename().string() + ")";
  return text;
}

std::string masks_text(const Video& v) {
  const std::size_t read = std::size_t(
      std::count_if(v.masks.begin(), v.masks.end(), [](const auto& m) { return !m.empty(); }));
  if (read == 0) return "none read";
  std::string text = std::to_string(read) + " of " + size_text(v.mask_size, v.mask_size);
  const int square = std::max(v.width, v.height);
  if (square > 0 && square % v.mask_size == 0) {
    text += " (frame square " + std::to_string(square) + " = " +
            std::to_string(square / v.mask_size) + " x " + std::to_string(v.mask_size) + ")";
  }
  const std::size_t empty =
      std::size_t(std::count_if(v.masks.begin(), v.masks.end(), [](const auto& m) {
        return !m.empty() && std::none_of(m.begin(), m.end(), [](float x) { return x > 0; });
      }));
  if (empty > 0) text += "; " + std::to_string(empty) + " empty";
  return text;
}

std::string humans_text(const Video& v) {
  std::string text =
      std::to_string(v.human_frame_count()) + " of " + std::to_string(v.frame_count()) + " frames";
  std::vector<std::size_t> without;
  for (std::size_t t = 0; t < v.humans.size(); ++t) {
    if (!v.humans[t]) without.push_back(t);
  }
  if (!without.empty() && without.size() < v.frame_count()) {
    text += "; none in frames";
    for (std::size_t i = 0; i < without.size() && i < kMaxListedFrames; ++i) {
      text += " " + std::to_string(without[i] + 1);
    }
    if (without.size() > kMaxListedFrames) text += " ...";
    text += " (1-based, in frame order)";
  }
  return text;
}

void print_body(const BodyLayout& b) {
  row("body", b.source + ": " + std::to_string(b.vertex_count) + " vertices, " +
                  std::to_string(b.joint_count) + " joints, palms " + std::to_string(b.left_palm) +
                  " (left) " + std::to_string(b.right_palm) + " (right), height " +
                  fmt(b.reference_height) + " units = " + fmt(b.height_cm) + " cm");
  std::string joints = "joints";
  for (const BodyJointField& field : kBodyJointFields) {
    joints += " " + std::string(field.name) + " " + std::to_string(b.joints.*field.member);
  }
  row("", joints);
}

void print_ground_truth(const Video& v) {
  if (const auto focal = v.focal()) {
    row("focal", fmt((*focal)[0]) + " x " + fmt((*focal)[1]) + " px (3d_info.txt)");
  } else {
    row("focal", "unknown (no readable 3d_info.txt)");
  }
  if (v.annotation) {
    const ObjectAnnotation& a = *v.annotation;
    row("ground truth",
        "pitch " + fmt(a.pitch) + ", yaw " + fmt(a.yaw) + ", roll " + fmt(a.roll) +
            " rad; translation " + fmt(a.translation_m[0]) + " " + fmt(a.translation_m[1]) + " " +
            fmt(a.translation_m[2]) + " m; dimensions " + fmt(a.dimensions_cm[0]) + " x " +
            fmt(a.dimensions_cm[1]) + " x " + fmt(a.dimensions_cm[2]) + " cm; CAD model " +
            a.cad_model_id + ", part " + std::to_string(a.part_id));
  }
  if (v.part_motion && !v.part_motion->empty()) {
    const auto [lo, hi] = std::minmax_element(v.part_motion->begin(), v.part_motion->end());
    row(v.annotation ? "" : "ground truth",
        "part motion: " + std::to_string(v.part_motion->size()) + " values from " + fmt(*lo) +
            " to " + fmt(*hi) + " (degrees or cm)");
  }
  if (!v.annotation && !v.part_motion) row("ground truth", "none");
}

// Ascending frames as runs: "3-7, 9" ("none" when empty).
std::string runs_text(const std::vector<uint32_t>& frames) {
  if (frames.empty()) return "none";
  std::string text;
  for (std::size_t i = 0; i < frames.size();) {
    std::size_t j = i;
    while (j + 1 < frames.size() && frames[j + 1] == frames[j] + 1) ++j;
    text += (text.empty() ? "" : ", ") + std::to_string(frames[i]);
    if (j > i) text += "-" + std::to_string(frames[j]);
    i = j + 1;
  }
  return text;
}

// The inferred interaction window, and the ground truth's with their overlap (Jaccard).
void print_window(const Video& v) {
  const InferredWindow w = infer_interaction_frames(v);
  row("window", "inferred " + runs_text(w.frames) + " (" + w.how + ")");
  if (!v.part_motion) return;
  const std::vector<uint32_t> gt = gt_interaction_frames(*v.part_motion, v.category);
  std::vector<uint32_t> common;
  std::set_intersection(w.frames.begin(), w.frames.end(), gt.begin(), gt.end(),
                        std::back_inserter(common));
  const std::size_t united = w.frames.size() + gt.size() - common.size();
  row("", "ground truth " + runs_text(gt) + " (jointstate.txt, the reference's rule); overlap " +
              (united == 0 ? std::string("-") : fmt(double(common.size()) / double(united))) +
              " (frames in both / in either)");
}

// Lists the category's CAD models, reading each; problems go to `problems`.
void inspect_cad(const std::filesystem::path& root, const Video& v,
                 std::vector<VideoProblem>& problems) {
  if (v.category.empty()) {
    problems.push_back(
        {Severity::Error,
         root.string() + ": cannot choose CAD models: the video's category is unknown"});
    return;
  }
  std::vector<std::string> ids;
  try {
    ids = list_cad_models(root, v.category);
  } catch (const Error& e) {
    if (e.kind() != ErrorKind::BadInput) throw;
    problems.push_back({Severity::Error, e.what()});
    return;
  }
  const std::filesystem::path dir = root / v.category;
  if (ids.empty()) {
    problems.push_back({Severity::Error, dir.string() + ": no CAD models"});
    return;
  }
  row("cad", dir.string() + ": " + count_of(ids.size(), "model"));
  std::optional<std::size_t> gt_movable;  // movable parts of the ground-truth model
  for (const std::string& id : ids) {
    ArticulatedModel m;
    try {
      m = read_cad_model(root, v.category, id);
    } catch (const Error& e) {
      if (e.kind() != ErrorKind::BadInput) throw;
      row("", id + ": unreadable");
      problems.push_back({Severity::Error, e.what()});
      continue;
    }
    std::string joints;
    for (const Joint& j : m.joints) {
      joints += joints.empty() ? "" : ", ";
      joints += j.type == JointType::Revolute ? "revolute" : "prismatic";
    }
    row("", id + ": " + std::to_string(m.vertices.size()) + " vertices, " +
                std::to_string(m.triangles.size()) + " triangles, " +
                std::to_string(m.movable_count()) + " movable (" + joints + ")");
    if (v.annotation && id == v.annotation->cad_model_id) gt_movable = m.movable_count();
  }
  if (!v.annotation) return;
  const ObjectAnnotation& a = *v.annotation;
  if (std::find(ids.begin(), ids.end(), a.cad_model_id) == ids.end()) {
    problems.push_back({Severity::Warning, dir.string() + ": the ground-truth CAD model " +
                                               a.cad_model_id + " (3d_info.txt) is not here"});
  } else if (gt_movable && a.part_id >= *gt_movable) {
    problems.push_back({Severity::Warning, (dir / a.cad_model_id).string() +
                                               ": the ground-truth part " +
                                               std::to_string(a.part_id) + " is not one of its " +
                                               std::to_string(*gt_movable) + " movable parts"});
  }
}

}  // namespace

int cmd_inspect(const std::vector<std::string>& argv) {
  Args args(argv, {"cad"}, {"help"});
  if (args.has("help")) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  if (args.positional().size() != 1) {
    throw bad_input("expected one VIDEO_DIR (hoifit inspect --help)");
  }
  const std::filesystem::path dir = args.positional()[0];
  Video v = load_video(dir, VideoLoadOptions{.collect_problems = true});

  row("video", dir.string());
  row("category", v.category.empty() ? "unknown" : v.category);
  row("frames", frames_text(v));
  row("masks", masks_text(v));
  row("humans", humans_text(v));
  print_body(v.body);
  print_ground_truth(v);
  if (args.has("cad")) inspect_cad(args.str("cad", ""), v, v.problems);
  if (v.usable()) print_window(v);

  const std::size_t errors =
      std::size_t(std::count_if(v.problems.begin(), v.problems.end(), [](const VideoProblem& p) {
        return p.severity == Severity::Error;
      }));
  row("problems", v.problems.empty() ? "none"
                                     : count_of(errors, "error") + ", " +
                                           count_of(v.problems.size() - errors, "warning"));
  for (const VideoProblem& p : v.problems) {
    std::printf("  %s: %s\n", p.severity == Severity::Error ? "error" : "warning",
                p.message.c_str());
  }
  const bool usable = errors == 0;
  std::puts(usable ? "usable" : "not usable");
  return usable ? 0 : 2;
}

}  // namespace hoifit::app
