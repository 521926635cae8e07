// hoifit: the result of fitting one video (`hoifit fit`, `hoifit batch`): what is written to
// OUT_DIR/<video>/result.json, and read back by `hoifit eval` and `hoifit render`.
//
// Schema "hoifit-result/1" (a JSON object; every key below is always present unless marked
// optional; lengths in cm, angles in radians unless a key says deg):
//
//   "schema": "hoifit-result/1",
//   "video": "b001-0001", "category": "dishwasher",
//   "backend": "cpu" | "vulkan", "device": "<device name>",
//   "frames": T, "mask_size": 256,
//   "chosen": {"cad_id": "1001", "part": 0, "hand": "left" | "right",
//              "contact_vertex": 123, "energy": <selection energy>},
//   "object": {"rotation": [[r00, r01, r02], [r10, ...], [r20, ...]],
//                   R acting on the flipped, scaled, articulated CAD (pose.hpp):
//                   V = R Psi(s ⊙ F v) + x; comparable with R_gt = Rx(pitch) Ry(yaw) Rz(roll)
//              "euler_xyz_rad": [pitch, yaw, roll]   R = Rx(pitch) Ry(yaw) Rz(roll),
//              "translation_cm": [x, y, z]           the CAD origin in the camera frame,
//              "dimensions_cm": [dx, dy, dz]         |s ⊙ (extent of the unposed CAD model)|,
//              "scale": [sx, sy, sz]                 s, model units -> cm},
//   "part_motion": [theta_0, ..., theta_{T-1}],   degrees (revolute) or cm (prismatic)
//   "motion_unit": "deg" | "cm",
//   "interaction_frames": [t, ...],               the frames the human terms used
//   "window": {"source": "auto" | "gt", "frames": [...],
//              "gt_frames": [...] or null (the reference's rule on jointstate.txt, when present)},
//   "human": {"translation_cm": [[x, y, z] or null per frame]},   the solved human fit
//   "combinations": [ {"cad_id", "part", "hand", "contact_vertex",
//                      "selection_energy" (null when failed), "total_energy",
//                      "terms": {"mask": .., "contact": .., ...} (weighted, final iteration),
//                      "failed": false, "failure": "<why>" (only when failed),
//                      "rescanned": false (whether it took the motion rescan's proposal;
//                      absent in older files: false)} ... ]
//                   in ranking order (settings.selection: by selection energy, with
//                   model-by-mask first by the model's lowest mask term), failed ones last;
//                   [0] is the chosen one,
//   "energy_curve": [selection energy of the chosen combination per iteration],
//   "timing": {"seconds": .., "iterations": N, "combinations": C, "frames": T,
//              "peak_rss_mb": ..},
//   "settings": {"weights": {...}, "sigma": 1e-4 (first blur, NDC^2), "sigma_final": ..
//                (the blur annealed to, NDC^2; == sigma when not annealed),
//                "sigma_anneal_iterations": [begin, end], "mask_size": 256 (as fitted),
//                "iterations": 200, "lr": 0.05, "init": "auto" | "reference" | "gt",
//                "selection": "model-by-mask" | "no-size" | "reference", "motion": "steps" |
//                "reference", "ground": "heels" | "reference", "window": "auto" | "gt",
//                "window_how": "..", "depth": "contact" | "reference", "rescan_at": 0.4
//                (the motion rescan's fraction of the iterations; 0: off), "focal_px": ..,
//                "hoifit_version": "0.1.0", "mask_size_requested": 0 (--mask-size; 0: the
//                video's own), "sigma_final_px2": 0.05 (--sigma-final), "only_model",
//                "only_part", "only_hand": --model, --part, --hand (null: all searched),
//                "backend": "cpu" | "vulkan", "device": ".." (the last two written by
//                hoifit fit/batch, as the top-level keys)}
#pragma once
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hoifit/body.hpp"

namespace hoifit {

inline constexpr const char* kResultSchema = "hoifit-result/1";

const char* hand_name(Hand hand);  // "left" / "right"

struct CombinationResult {
  std::string cad_id;
  uint32_t part = 0;
  Hand hand = Hand::Left;
  uint32_t contact_vertex = 0;
  std::optional<double> selection_energy;  // nullopt when failed
  double total_energy = 0.0;
  std::map<std::string, double> terms;  // weighted terms at the final iteration
  bool failed = false;
  std::string failure;
  bool rescanned = false;  // took the motion rescan's proposal (SearchOptions::rescan_at)
};

struct FitResult {
  std::string video, category, backend, device;
  uint32_t frames = 0, mask_size = 0;
  // chosen
  std::string cad_id;
  uint32_t part = 0;
  Hand hand = Hand::Left;
  uint32_t contact_vertex = 0;
  double energy = 0.0;
  // object
  std::array<std::array<double, 3>, 3> rotation{};
  std::array<double, 3> euler_xyz_rad{}, translation_cm{}, dimensions_cm{}, scale{};
  std::vector<double> part_motion;  // deg or cm
  std::string motion_unit;          // "deg" / "cm"
  std::vector<uint32_t> interaction_frames;
  std::string window_source;  // "auto" / "gt"
  std::optional<std::vector<uint32_t>> gt_window;
  std::vector<std::optional<std::array<double, 3>>> human_translation_cm;
  std::vector<CombinationResult> combinations;
  std::vector<double> energy_curve;
  // timing
  double seconds = 0.0, peak_rss_mb = 0.0;
  uint32_t iterations = 0, combination_count = 0;
  // settings, kept as JSON text (an object) so that new settings need no schema change
  std::string settings_json = "{}";
};

// Writes `result` to `path` atomically (write_json_atomic; the folder must exist).
// Non-finite numbers are written as null. What read_result would refuse is not written:
// Error (Internal) "<path>: key '...' ... (result not written)" for a backend other than
// "cpu"/"vulkan", a motion_unit other than "deg"/"cm", a window_source other than
// "auto"/"gt", part_motion or human_translation_cm without one entry per frame, a frame
// index >= frames, or a settings_json that is not a JSON object.
void write_result(const std::filesystem::path& path, const FitResult& result);
// Reads a result.json. Error (BadInput) "<path>: <problem>" for a missing or malformed file,
// a wrong schema, a missing key or a value of the wrong type or length, naming the key
// ("<path>: key 'object.rotation' must be a 3x3 array of numbers", "<path>: missing key
// 'chosen.cad_id'"). A null number reads as NaN (a null selection_energy as nullopt);
// window.frames must equal interaction_frames and timing.frames must equal frames; keys
// not in the schema are ignored. settings_json is the "settings" object, dumped.
FitResult read_result(const std::filesystem::path& path);
// read_result's parser on text already read; `name` starts its messages (the fuzz target's
// entry).
FitResult parse_result_text(std::string_view text, const std::string& name);

// Below this relative margin a model choice is reported as close (hoifit fit, hoifit eval).
inline constexpr double kCloseModelMargin = 0.02;

// How close a result's model choice was, from its combinations: the chosen model's value
// and the best other model's, by the result's selection (settings.selection:
// "model-by-mask" compares each model's lowest mask term; "no-size" and "reference" their
// best selection energy; failed combinations left out). relative() is (next - chosen) /
// chosen: a few percent means that rounding (the two backends, issue 5's note) or a small
// change of the inputs may choose the other model; below 0, the chosen model is not the
// lowest by this measure (a hand-edited file). nullopt when settings.selection is absent
// (results from before it was written chose by a sum not all in the file), no other model
// has a finished combination, or a value is not finite and positive.
struct ModelMargin {
  std::string by;  // "lowest mask term" | "selection energy"
  double chosen = 0.0, next = 0.0;
  std::string next_cad_id;
  double relative() const { return (next - chosen) / chosen; }
  bool close() const { return relative() >= 0 && relative() < kCloseModelMargin; }
};
std::optional<ModelMargin> model_margin(const FitResult& result);

// A settings object (FitResult::settings_json, or options_settings_json) flattened one
// level, for comparing two results' settings: "iterations" -> "200", an object's entries as
// "weights.facing" -> "0.5"; values as compact JSON text, a float with an integral value
// as the integer (80.0 -> "80"). nullopt when the text is not a JSON object.
std::optional<std::map<std::string, std::string>> flat_settings(const std::string& settings_json);

}  // namespace hoifit
