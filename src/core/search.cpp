// The batched combination search (search.hpp).
#include "hoifit/search.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <numeric>
#include <tuple>
#include <utility>

#include "core/chain.hpp"
#include "hoifit/adam.hpp"
#include "hoifit/error.hpp"
#include "hoifit/version.hpp"

namespace hoifit {
namespace {

using P = ParamLayout;
constexpr double kPi = 3.14159265358979323846;

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_maxrss) / 1024.0;  // Linux: kilobytes
}

Vec3d normalized(const Vec3d& v) {
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (!(n > 1e-12)) return v;
  return {v[0] / n, v[1] / n, v[2] / n};
}

}  // namespace

double reference_size_guess(std::string_view category, std::string_view cad_id) {
  if (category == "laptop") return 5.0;
  if (cad_id == "10797") return 20.0;  // the reference's small fridge
  if (category == "refrigerator") return 100.0;
  return 50.0;
}

namespace {

using Models = std::vector<std::shared_ptr<const ArticulatedModel>>;

// The focal length (full-resolution pixels): 3d_info.txt's, else SearchOptions::focal.
std::array<double, 2> focal_length(const Video& video, const SearchOptions& options) {
  if (const auto focal = video.focal()) return *focal;
  if (options.focal) return {*options.focal, *options.focal};
  throw bad_input(video.dir.string() +
                  ": no focal length (no 3d_info.txt); give one with --focal PIXELS");
}

// The models the search may choose from (SearchOptions::model_id).
Models chosen_models(const Models& all_models, const Video& video, const SearchOptions& options) {
  Models models;
  for (const auto& model : all_models) {
    if (options.model_id && model->id != *options.model_id) continue;
    models.push_back(model);
  }
  if (models.empty()) {
    throw bad_input(options.model_id ? "no CAD model '" + *options.model_id + "' for category '" +
                                           video.category + "'"
                                     : "no CAD model for category '" + video.category + "'");
  }
  return models;
}

// The interaction frames the human-object terms use (SearchOptions::window), how they were
// found, and the reference's rule on jointstate.txt when the video has one.
struct Window {
  std::vector<uint32_t> frames;
  std::string how;
  std::optional<std::vector<uint32_t>> truth;
};

Window interaction_window(const Video& video, const SearchOptions& options) {
  Window window;
  if (video.part_motion) {
    window.truth = gt_interaction_frames(*video.part_motion, video.category);
  }
  if (options.window == WindowMode::Gt) {
    if (!window.truth) throw bad_input(video.dir.string() + ": --window gt needs jointstate.txt");
    window.frames = *window.truth;
    window.how = "ground truth (jointstate.txt, the reference's rule)";
  } else {
    InferredWindow inferred = infer_interaction_frames(video);
    window.frames = std::move(inferred.frames);
    window.how = std::move(inferred.how);
  }
  return window;
}

// Every combination of the models' movable parts x hands x contact vertices (SearchOptions
// part and hand restrict them), their scale ratios the reference's size guesses.
std::vector<Combination> make_combinations(const Models& models, const std::string& category,
                                           const SearchOptions& options) {
  std::vector<Combination> combos;
  for (uint32_t mi = 0; mi < models.size(); ++mi) {
    const ArticulatedModel& model = *models[mi];
    if (model.movable_count() == 0) {
      throw bad_input("CAD model " + model.id + ": no movable part");
    }
    const Aabb box = bounding_box(model);
    for (uint32_t part = 0; part < model.movable_count(); ++part) {
      if (options.part && *options.part != part) continue;
      for (Hand hand : {Hand::Left, Hand::Right}) {
        if (options.hand && *options.hand != hand) continue;
        for (uint32_t contact : model.parts[part].contacts) {
          Combination combo;
          combo.model = mi;
          combo.part = part;
          combo.hand = hand;
          combo.contact_vertex = contact;
          for (int k = 0; k < 3; ++k) {
            combo.ratio[k] = double(box.max[k] - box.min[k]) *
                             reference_size_guess(category, model.id);
          }
          combos.push_back(combo);
        }
      }
    }
  }
  if (combos.empty()) {
    throw bad_input("no combination to search (no movable part with contact vertices" +
                    std::string(options.part ? " matches --part" : "") + ")");
  }
  return combos;
}

// The reference's start (search.hpp: identity rotations, (0, 0, 250) cm, motion 0, unit
// scale multipliers).
std::vector<double> reference_start(uint32_t frames) {
  std::vector<double> p(P::size(frames), 0.0);
  p[P::kR6 + 0] = 1, p[P::kR6 + 4] = 1;
  p[P::kContactR6 + 0] = 1, p[P::kContactR6 + 4] = 1;
  p[P::kX + 2] = 2.5;
  for (int k = 0; k < 3; ++k) p[P::kScale + k] = 1.0;
  return p;
}

// x and y (m) of the point at depth z (cm) that projects to the masks' box centre.
std::array<double, 2> centre_at_depth(const Video& video, const FitProblem& problem, double z,
                                      double fx, double fy) {
  const int side = std::max(video.width, video.height);
  const double u = (*problem.mask_center)[0] - 0.5 * (side - video.width);
  const double v = (*problem.mask_center)[1] - 0.5 * (side - video.height);
  return {(u - problem.camera.cx) * z / fx / 100.0, (v - problem.camera.cy) * z / fy / 100.0};
}

// The masks' box diagonal (median over non-empty masks), in full-resolution pixels.
std::optional<double> mask_box_diagonal(const Video& video) {
  std::vector<double> diagonals;
  for (const auto& mask : video.masks) {
    int x0 = video.mask_size, x1 = -1, y0 = video.mask_size, y1 = -1;
    for (int y = 0; y < video.mask_size; ++y) {
      for (int x = 0; x < video.mask_size; ++x) {
        if (mask[std::size_t(y) * video.mask_size + x] > 0) {
          x0 = std::min(x0, x), x1 = std::max(x1, x);
          y0 = std::min(y0, y), y1 = std::max(y1, y);
        }
      }
    }
    if (y1 >= y0) diagonals.push_back(std::hypot(double(x1 - x0 + 1), double(y1 - y0 + 1)));
  }
  if (diagonals.empty()) return std::nullopt;
  std::sort(diagonals.begin(), diagonals.end());
  return diagonals[diagonals.size() / 2] * double(std::max(video.width, video.height)) /
         video.mask_size;
}

// --init auto's start shared by all combinations (search.hpp): the rotation from the
// person's facing and ground normals, the depth of the body over the window, x and y from
// the masks' box centre at that depth. Returns that depth (cm; 250 without a person).
double start_from_person(const Video& video, const FitProblem& problem, const HumanTrack& human,
                         const std::vector<uint32_t>& window, double fx, double fy,
                         std::vector<double>& initial) {
  Vec3d facing{}, ground{};
  double depth = 0;
  int n_depth = 0;
  for (uint32_t t = 0; t < video.frame_count(); ++t) {
    if (!human.translation_cm[t]) continue;
    const bool care = std::find(window.begin(), window.end(), t) != window.end();
    if (human.ground[t]) {
      for (int k = 0; k < 3; ++k) ground[k] += (*human.ground[t])[k];
    }
    if (human.facing[t] && (care || window.empty())) {
      for (int k = 0; k < 3; ++k) facing[k] += (*human.facing[t])[k];
    }
    if (care || window.empty()) {
      depth += (*human.translation_cm[t])[2];
      ++n_depth;
    }
  }
  const Vec3d up = normalized(ground);
  Vec3d front = facing;
  const double along = front[0] * up[0] + front[1] * up[1] + front[2] * up[2];
  for (int k = 0; k < 3; ++k) front[k] -= along * up[k];
  front = normalized(front);
  const double front_norm =
      std::sqrt(front[0] * front[0] + front[1] * front[1] + front[2] * front[2]);
  const double up_norm = std::sqrt(up[0] * up[0] + up[1] * up[1] + up[2] * up[2]);
  if (front_norm > 0.5 && up_norm > 0.5) {
    // R e_y = -up, R e_z = front, R e_x = R e_y x R e_z.
    const Vec3d ey{-up[0], -up[1], -up[2]};
    const Vec3d ex{ey[1] * front[2] - ey[2] * front[1], ey[2] * front[0] - ey[0] * front[2],
                   ey[0] * front[1] - ey[1] * front[0]};
    const Mat3d R{{{ex[0], ey[0], front[0]}, {ex[1], ey[1], front[1]}, {ex[2], ey[2], front[2]}}};
    const std::array<double, 6> r6 = rotation_6d_from_matrix(R);
    std::copy(r6.begin(), r6.end(), initial.begin() + P::kR6);
  }
  const double auto_depth = n_depth > 0 ? depth / n_depth : 250.0;
  initial[P::kX + 2] = auto_depth / 100.0;
  if (problem.mask_center) {
    const std::array<double, 2> xy = centre_at_depth(video, problem, auto_depth, fx, fy);
    initial[P::kX + 0] = xy[0], initial[P::kX + 1] = xy[1];
  }
  return auto_depth;
}

// --init auto per combination: the object's front is where the chosen palm touches it, so
// its centre lies half its depth beyond the palm. With a uniform scale s that makes the
// model's front diagonal (x-y extent) as long as the masks' box diagonal d_px at depth z,
// s = d_px z / (f e_xy), the centre's depth solves z = z_palm + s e_z / 2, i.e.
// z = z_palm / (1 - d_px e_z / (2 f e_xy)). Without palms: the body's depth.
void place_at_palm(const Video& video, const FitProblem& problem, const HumanTrack& human,
                   const std::vector<uint32_t>& window, double fx, double fy, double body_depth,
                   std::optional<double> diagonal_px, const ArticulatedModel& model,
                   Combination& combo, std::vector<double>& p) {
  const Aabb box = bounding_box(model);
  const double ey = std::max(1e-6, std::hypot(double(box.max[0] - box.min[0]),
                                               double(box.max[1] - box.min[1])));
  const double ez = std::max(0.0, double(box.max[2] - box.min[2]));
  double palm = 0;
  int n = 0;
  for (uint32_t t : window) {
    if (const auto& q = human.palm_cm[int(combo.hand)][t]) palm += (*q)[2], ++n;
  }
  double z = body_depth;
  if (n > 0 && diagonal_px) {
    const double k = *diagonal_px * ez / (2.0 * fy * ey);
    z = palm / n / std::max(0.2, 1.0 - k);
  } else if (n > 0) {
    z = palm / n;
  }
  p[P::kX + 2] = z / 100.0;
  if (problem.mask_center) {
    const std::array<double, 2> xy = centre_at_depth(video, problem, z, fx, fy);
    p[P::kX + 0] = xy[0], p[P::kX + 1] = xy[1];
  }
  if (diagonal_px) {
    const double height_cm = *diagonal_px * z / fy;
    for (int k = 0; k < 3; ++k) combo.ratio[k] = height_cm / ey;
  }
}

// --init auto per combination: the part's motion follows the palm through the window. The
// contact term matches the contact vertex's curve to the palm's up to a rigid motion, so
// what the palm gives is how far it has moved from the window's first frame, |p_t - p_0|:
// for a revolute part whose contact vertex lies r from the axis, the chord 2 r sin(theta/2);
// for a prismatic one, the offset itself. The motion starts at 0 (closed, as the
// reference's start) in the window's first frame, opens in the direction its range allows,
// clamped to the range, and holds its last value after the window (and 0 before it).
void follow_palm(const FitProblem& problem, const HumanTrack& human,
                 const std::vector<uint32_t>& window, const ArticulatedModel& model,
                 const Combination& combo, std::vector<double>& p) {
  if (window.empty()) return;
  const Joint& joint = model.joints[combo.part];
  const bool prismatic = joint.type == JointType::Prismatic;
  const double direction = std::abs(joint.upper) >= std::abs(joint.lower) ? 1.0 : -1.0;
  // The contact vertex's distance from the axis, in cm at the start's scale (the part
  // turns about the unscaled axis through the scaled origin, pose.cpp; prismatic motion is
  // a translation in cm after the scaling).
  const auto& v = model.vertices[combo.contact_vertex];
  Vec3d d{};
  for (int k = 0; k < 3; ++k) d[k] = combo.ratio[k] * (double(v[k]) - joint.origin[k]);
  const Vec3d& axis = joint.axis;
  const double along = d[0] * axis[0] + d[1] * axis[1] + d[2] * axis[2];
  const double r =
      std::hypot(d[0] - along * axis[0], d[1] - along * axis[1], d[2] - along * axis[2]);
  const auto& palms = human.palm_cm[int(combo.hand)];
  std::optional<Vec3d> start;
  double theta = 0;  // the joint's value as stored (radians, or cm / 100)
  std::vector<double> resolved = resolve_motion(problem, p);
  const uint32_t first = *std::min_element(window.begin(), window.end());
  const uint32_t last = *std::max_element(window.begin(), window.end());
  for (uint32_t t = first; t < problem.frames; ++t) {
    if (t <= last && palms[t]) {
      const Vec3d& q = *palms[t];
      if (!start) start = q;
      const double chord = std::hypot(q[0] - (*start)[0], q[1] - (*start)[1], q[2] - (*start)[2]);
      // Stored as the parameters store it (prismatic: cm / 100), which is what the range
      // term compares with the joint's limits.
      const double value =
          prismatic ? chord / 100.0
                    : (r > 1e-6 ? 2.0 * std::asin(std::min(1.0, chord / (2.0 * r))) : 0.0);
      theta = std::clamp(direction * value, joint.lower, joint.upper);
    }
    resolved[P::kMotion + t] = theta;
  }
  p = raw_motion(problem, resolved);
}

// --init gt: the true model's and part's combinations start at the ground truth.
void start_at_truth(const Video& video, const FitProblem& problem, const Models& models,
                    const std::vector<Combination>& combos,
                    std::vector<std::vector<double>>& params) {
  if (!video.annotation || !video.part_motion) {
    throw bad_input(video.dir.string() + ": --init gt needs 3d_info.txt and jointstate.txt");
  }
  const ObjectAnnotation& a = *video.annotation;
  const std::array<double, 6> r6 =
      rotation_6d_from_matrix(rotation_from_euler_xyz(a.pitch, a.yaw, a.roll));
  std::size_t started = 0;
  for (std::size_t c = 0; c < combos.size(); ++c) {
    const ArticulatedModel& model = *models[combos[c].model];
    if (model.id != a.cad_model_id || combos[c].part != a.part_id) continue;
    const Aabb box = bounding_box(model);
    const bool prismatic = model.joints[combos[c].part].type == JointType::Prismatic;
    std::vector<double>& p = params[c];
    std::copy(r6.begin(), r6.end(), p.begin() + P::kR6);
    for (int k = 0; k < 3; ++k) {
      p[P::kX + k] = a.translation_m[k];  // cm / 100
      p[P::kScale + k] =
          a.dimensions_cm[k] / std::max(1e-9, double(box.max[k] - box.min[k])) / combos[c].ratio[k];
    }
    for (uint32_t t = 0; t < video.frame_count(); ++t) {
      const double m = (*video.part_motion)[t];
      p[P::kMotion + t] = prismatic ? m / 100.0 : m * std::numbers::pi / 180.0;
    }
    p = raw_motion(problem, p);
    ++started;
  }
  if (started == 0) {
    throw bad_input(video.dir.string() + ": --init gt: the true model " + a.cad_model_id +
                    " part " + std::to_string(a.part_id) + " is not among the combinations");
  }
}

// The initial parameters of every combination (SearchOptions::init); --init auto also sets
// the combinations' scale ratios.
std::vector<std::vector<double>> initial_parameters(const Video& video, const FitProblem& problem,
                                                    const HumanTrack& human,
                                                    const std::vector<uint32_t>& window,
                                                    double fx, double fy, const Models& models,
                                                    std::vector<Combination>& combos,
                                                    InitMode init) {
  std::vector<double> initial = reference_start(uint32_t(video.frame_count()));
  double body_depth = 250.0;
  std::optional<double> diagonal_px;
  if (init != InitMode::Reference) {
    body_depth = start_from_person(video, problem, human, window, fx, fy, initial);
    diagonal_px = mask_box_diagonal(video);
  }
  std::vector<std::vector<double>> params(combos.size(), initial);
  if (init != InitMode::Reference) {
    for (std::size_t c = 0; c < combos.size(); ++c) {
      place_at_palm(video, problem, human, window, fx, fy, body_depth, diagonal_px,
                    *models[combos[c].model], combos[c], params[c]);
      follow_palm(problem, human, window, *models[combos[c].model], combos[c], params[c]);
    }
  }
  if (init == InitMode::Truth) start_at_truth(video, problem, models, combos, params);
  return params;
}

// The combinations in ranking order (SearchOptions::selection): by the selection energy,
// with ModelByMask first by the lowest mask term its model's combinations reach; failed
// ones last.
std::vector<std::size_t> rank_combinations(const std::vector<Combination>& combos,
                                           std::size_t model_count,
                                           const std::vector<bool>& failed,
                                           const std::vector<std::optional<TermValues>>& terms,
                                           SelectionMode mode) {
  const bool with_size = mode == SelectionMode::Reference;
  const auto selection = [&](std::size_t c) { return terms[c]->selection(with_size); };
  std::vector<double> model_mask(model_count, std::numeric_limits<double>::infinity());
  for (std::size_t c = 0; c < combos.size(); ++c) {
    double& m = model_mask[combos[c].model];
    if (!failed[c]) m = std::min(m, terms[c]->mask);
  }
  const bool by_mask = mode == SelectionMode::ModelByMask;
  std::vector<std::size_t> order(combos.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (failed[a] != failed[b]) return !failed[a];
    if (failed[a]) return false;
    const std::size_t ma = combos[a].model, mb = combos[b].model;
    if (by_mask && ma != mb) {
      if (model_mask[ma] != model_mask[mb]) return model_mask[ma] < model_mask[mb];
      return ma < mb;
    }
    return selection(a) < selection(b);
  });
  return order;
}

// The blur's annealing: from iteration begin to end (options.anneal_begin/end of the
// iterations).
std::pair<uint32_t, uint32_t> anneal_iterations(const SearchOptions& options) {
  const auto begin = uint32_t(std::lround(options.anneal_begin * options.iterations));
  return {begin, std::max(begin, uint32_t(std::lround(options.anneal_end * options.iterations)))};
}

}  // namespace

std::string options_settings_json(const SearchOptions& options) {
  nlohmann::json settings;
  nlohmann::json weights = nlohmann::json::object();
  for (const WeightField& field : kWeightFields) {
    weights[std::string(field.name)] = options.weights.*(field.member);
  }
  settings["weights"] = weights;
  settings["sigma"] = options.sigma;
  const auto [anneal_begin, anneal_end] = anneal_iterations(options);
  settings["sigma_anneal_iterations"] = {anneal_begin, anneal_end};
  settings["mask_size_requested"] = options.mask_size;  // 0: the video's own
  settings["sigma_final_px2"] = options.sigma_final_px2;
  // The search's restrictions (null: all).
  settings["only_model"] = options.model_id ? nlohmann::json(*options.model_id) : nlohmann::json();
  settings["only_part"] = options.part ? nlohmann::json(*options.part) : nlohmann::json();
  settings["only_hand"] =
      options.hand ? nlohmann::json(hand_name(*options.hand)) : nlohmann::json();
  settings["iterations"] = options.iterations;
  settings["lr"] = options.lr;
  settings["init"] = kInitNames[size_t(options.init)];
  settings["selection"] = kSelectionNames[size_t(options.selection)];
  settings["motion"] = kMotionNames[options.motion_steps ? 1 : 0];
  settings["ground"] = kGroundNames[size_t(options.ground)];
  settings["window"] = kWindowNames[size_t(options.window)];
  settings["depth"] = kDepthNames[size_t(options.depth)];
  settings["rescan_at"] = options.rescan_at;
  return settings.dump();
}

namespace {

// result.json's settings: everything that chose this result besides the inputs (those of
// the options, options_settings_json, and those the video decided).
std::string settings_json(const SearchOptions& options, const FitProblem& problem,
                          const std::string& window_how, double fx) {
  nlohmann::json settings = nlohmann::json::parse(options_settings_json(options));
  settings["sigma_final"] = problem.sigma_final;
  settings["mask_size"] = problem.mask_size;
  settings["window_how"] = window_how;
  settings["focal_px"] = fx;
  settings["hoifit_version"] = kHoifitVersion;
  return settings.dump();
}

constexpr int kRescanLevels = 7;

// The motion rescan (SearchOptions::rescan_at) of the active combinations; marks in
// `rescanned` the combinations that took their proposal. The energy's terms that depend on a free
// frame's motion are its mask term (the renderer's, per frame) and the smoothness of its steps
// (energy.cpp), with the mask centre term through the rendered centroid: the Viterbi pass minimises
// the first two exactly over the states, and the whole energy (forward) decides whether to keep it.
void rescan_motion(BatchEnergy& energy, const FitProblem& problem, const HumanTrack& human,
                   const Models& models, const std::vector<Combination>& combos,
                   const std::vector<bool>& failed, uint32_t iteration,
                   std::vector<std::vector<double>>& params, std::vector<Adam>& adam,
                   std::vector<bool>& rescanned) {
  const uint32_t T = problem.frames;
  std::vector<std::size_t> active;
  for (std::size_t c = 0; c < combos.size(); ++c) {
    if (!failed[c]) active.push_back(c);
  }
  if (active.empty() || problem.interaction.empty() || T < 2) return;
  const uint32_t first = *std::min_element(problem.interaction.begin(), problem.interaction.end());
  std::vector<Combination> batch;
  for (std::size_t c : active) batch.push_back(combos[c]);
  auto forward = [&](const std::vector<Combination>& which,
                     const std::vector<std::vector<double>>& candidate) {
    std::vector<const std::vector<double>*> pointers;
    for (const auto& p : candidate) pointers.push_back(&p);
    return energy.evaluate(which, pointers, iteration, false);
  };
  std::vector<std::vector<double>> now, resolved;
  for (std::size_t c : active) {
    now.push_back(params[c]);
    resolved.push_back(resolve_motion(problem, params[c]));
  }
  const std::vector<BatchEnergy::Evaluation> current = forward(batch, now);
  // levels[l][i]: combination active[i] with the part at level l in every frame.
  std::vector<std::vector<BatchEnergy::Evaluation>> levels;
  std::vector<std::vector<double>> values(active.size());
  for (int l = 0; l < kRescanLevels; ++l) {
    std::vector<std::vector<double>> candidate;
    for (std::size_t i = 0; i < active.size(); ++i) {
      const Joint& joint = models[combos[active[i]].model]->joints[combos[active[i]].part];
      const double value = joint.lower + (joint.upper - joint.lower) * l / (kRescanLevels - 1);
      values[i].push_back(value);
      std::vector<double> p = resolved[i];
      for (uint32_t t = 0; t < T; ++t) p[P::kMotion + t] = value;
      candidate.push_back(raw_motion(problem, p));
    }
    levels.push_back(forward(batch, candidate));
  }
  // The smoothness as the energy has it: w mean over the steps it counts.
  const uint32_t steps = problem.smooth_steps();
  std::vector<double> step_weight(T - 1, 0.0);
  for (uint32_t t = 0; t + 1 < T; ++t) {
    if (problem.smooth_step(t)) step_weight[t] = problem.weights.smooth / double(steps);
  }

  std::vector<std::size_t> changed;
  std::vector<std::vector<double>> proposals;
  for (std::size_t i = 0; i < active.size(); ++i) {
    const std::size_t c = active[i];
    if (!current[i].finite) continue;
    bool levels_finite = true;
    for (int l = 0; l < kRescanLevels; ++l) levels_finite = levels_finite && levels[l][i].finite;
    if (!levels_finite) continue;
    const auto& palms = human.palm_cm[int(combos[c].hand)];
    // Per frame its states: state 0 its current value, and a free frame also the levels.
    std::vector<std::vector<ChainState>> states(T);
    for (uint32_t t = 0; t < T; ++t) {
      states[t].push_back({resolved[i][P::kMotion + t], current[i].frame_mask[t]});
      const bool held = t <= first || (problem.in_interaction[t] && palms[t]);
      if (held) continue;
      for (int l = 0; l < kRescanLevels; ++l) {
        states[t].push_back({values[i][l], levels[l][i].frame_mask[t]});
      }
    }
    const std::vector<std::size_t> picked = cheapest_chain(states, step_weight);
    std::vector<double> proposal = resolved[i];
    bool moved = false;
    for (uint32_t t = 0; t < T; ++t) {
      moved = moved || picked[t] != 0;
      proposal[P::kMotion + t] = states[t][picked[t]].value;
    }
    if (!moved) continue;
    changed.push_back(i);
    proposals.push_back(raw_motion(problem, proposal));
  }
  if (changed.empty()) return;
  std::vector<Combination> which;
  for (std::size_t i : changed) which.push_back(combos[active[i]]);
  const std::vector<BatchEnergy::Evaluation> after = forward(which, proposals);
  for (std::size_t j = 0; j < changed.size(); ++j) {
    const std::size_t i = changed[j], c = active[i];
    if (!after[j].finite || !(after[j].total < current[i].total)) continue;
    params[c] = proposals[j];
    if (!adam[c].m.empty()) {
      for (uint32_t t = 0; t < T; ++t) adam[c].m[P::kMotion + t] = adam[c].v[P::kMotion + t] = 0;
    }
    rescanned[c] = true;
  }
}

}  // namespace

FitResult fit_video(const Video& input_video, const Models& all_models, Rasterizer& rasterizer,
                    const SearchOptions& options) {
  std::optional<Video> reduced;
  if (options.mask_size != 0 && options.mask_size != uint32_t(input_video.mask_size)) {
    reduced = input_video;
    reduced->masks = reduce_masks(input_video.masks, uint32_t(input_video.mask_size),
                                  options.mask_size);
    reduced->mask_size = int(options.mask_size);
  }
  const Video& video = reduced ? *reduced : input_video;
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  if (!video.usable()) throw bad_input(video.dir.string() + ": the video has errors");
  if (options.iterations == 0) throw bad_input("--iters must be at least 1");
  const uint32_t T = uint32_t(video.frame_count());
  const auto [fx, fy] = focal_length(video, options);
  const Models models = chosen_models(all_models, video, options);

  // The human track (once per video, shared by every combination) and the interaction
  // window, from the video's own masks whatever --mask-size.
  const HumanTrack human = fit_human(video, fx, fy, options.ground);
  const Window window = interaction_window(input_video, options);

  FitProblem problem =
      make_video_problem(video, fx, fy, window.frames, options.weights, options.iterations, human);
  problem.depth_mode = options.depth;
  problem.motion_steps = options.motion_steps;
  problem.sigma = options.sigma;
  problem.sigma_final = options.sigma;
  if (options.sigma_final_px2 > 0) {
    const double half = 0.5 * double(problem.mask_size);
    problem.sigma_final = std::min(options.sigma, options.sigma_final_px2 / (half * half));
  }
  std::tie(problem.anneal_begin, problem.anneal_end) = anneal_iterations(options);

  std::vector<Combination> combos = make_combinations(models, video.category, options);
  const std::size_t C = combos.size();
  std::vector<std::vector<double>> params =
      initial_parameters(video, problem, human, window.frames, fx, fy, models, combos,
                         options.init);

  // The search: one batch of all active combinations x all frames per iteration, Adam on the
  // host for each combination.
  BatchEnergy energy(problem, models, rasterizer, options.threads);
  std::vector<Adam> adam(C);
  std::vector<bool> failed(C, false), rescanned(C, false);
  std::vector<std::string> failure(C);
  std::vector<std::vector<double>> curves(C);
  const bool with_size = options.selection == SelectionMode::Reference;

  auto run = [&](uint32_t iteration, bool gradients) {
    std::vector<std::size_t> active;
    for (std::size_t c = 0; c < C; ++c) {
      if (!failed[c]) active.push_back(c);
    }
    std::vector<Combination> batch;
    std::vector<const std::vector<double>*> batch_params;
    for (std::size_t c : active) {
      batch.push_back(combos[c]);
      batch_params.push_back(&params[c]);
    }
    std::vector<BatchEnergy::Evaluation> results;
    if (!batch.empty()) results = energy.evaluate(batch, batch_params, iteration, gradients);
    for (std::size_t i = 0; i < active.size(); ++i) {
      const std::size_t c = active[i];
      if (options.inject_failure && *options.inject_failure == c &&
          iteration >= options.inject_failure_iteration) {
        results[i].total = std::numeric_limits<double>::quiet_NaN();
        results[i].finite = false;
      }
    }
    return std::make_pair(active, results);
  };

  const uint32_t rescan_iteration =
      options.rescan_at > 0 ? uint32_t(std::lround(options.rescan_at * options.iterations))
                            : options.iterations;
  for (uint32_t iteration = 0; iteration < options.iterations; ++iteration) {
    if (options.stop != nullptr && options.stop->load()) throw interrupted_error();
    if (iteration == rescan_iteration && iteration > 0) {
      rescan_motion(energy, problem, human, models, combos, failed, iteration, params, adam,
                    rescanned);
    }
    auto [active, results] = run(iteration, true);
    const double lr = step_learning_rate(options.lr, iteration, options.iterations);
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < active.size(); ++i) {
      const std::size_t c = active[i];
      if (!results[i].finite) {
        failed[c] = true;
        failure[c] = "non-finite energy or gradient at iteration " + std::to_string(iteration);
        continue;
      }
      curves[c].push_back(results[i].terms.selection(with_size));
      best = std::min(best, results[i].total);
      adam[c].step(params[c], results[i].grad, lr);
    }
    if (options.progress) {
      SearchProgress progress;
      progress.iteration = iteration + 1;
      progress.iterations = options.iterations;
      progress.combinations = uint32_t(C);
      progress.active = uint32_t(std::count(failed.begin(), failed.end(), false));
      progress.best_energy = best;
      progress.seconds = elapsed();
      options.progress(progress);
    }
  }

  // Final evaluation at the returned parameters (no gradient).
  auto [active, results] = run(options.iterations, false);
  std::vector<std::optional<TermValues>> final_terms(C);
  std::vector<double> final_total(C, 0.0);
  for (std::size_t i = 0; i < active.size(); ++i) {
    const std::size_t c = active[i];
    if (!results[i].finite) {
      failed[c] = true;
      failure[c] = "non-finite energy at the final evaluation";
      continue;
    }
    final_terms[c] = results[i].terms;
    final_total[c] = results[i].total;
  }
  const std::vector<std::size_t> order =
      rank_combinations(combos, models.size(), failed, final_terms, options.selection);
  if (failed[order[0]]) {
    throw internal_error("every combination failed (" + failure[order[0]] + ")");
  }

  FitResult result;
  result.video = video.name;
  result.category = video.category;
  result.frames = T;
  result.mask_size = uint32_t(video.mask_size);
  const auto selection = [&](std::size_t c) { return final_terms[c]->selection(with_size); };
  for (std::size_t c : order) {
    CombinationResult r;
    const ArticulatedModel& model = *models[combos[c].model];
    r.cad_id = model.id;
    r.part = combos[c].part;
    r.hand = combos[c].hand;
    r.contact_vertex = combos[c].contact_vertex;
    r.failed = failed[c];
    r.failure = failure[c];
    r.rescanned = rescanned[c];
    if (!failed[c]) {
      r.selection_energy = selection(c);
      r.total_energy = final_total[c];
      for (const auto& [name, value] : term_list(*final_terms[c])) r.terms[name] = value;
    }
    result.combinations.push_back(r);
  }
  const std::size_t best = order[0];
  const Combination& combo = combos[best];
  const ArticulatedModel& model = *models[combo.model];
  const std::vector<double> p = resolve_motion(problem, params[best]);
  result.cad_id = model.id;
  result.part = combo.part;
  result.hand = combo.hand;
  result.contact_vertex = combo.contact_vertex;
  result.energy = selection(best);
  std::array<double, 6> r6;
  std::copy_n(p.begin() + P::kR6, 6, r6.begin());
  result.rotation = rotation_from_6d(r6);
  result.euler_xyz_rad = euler_xyz(result.rotation);
  const Aabb box = bounding_box(model);
  for (int k = 0; k < 3; ++k) {
    result.translation_cm[k] = 100.0 * p[P::kX + k];
    result.scale[k] = p[P::kScale + k] * combo.ratio[k];
    // A size is positive even where a scale multiplier crossed zero (a mirrored box fits
    // the same silhouette), as the reference's max - min of the scaled vertices is.
    result.dimensions_cm[k] = std::abs(result.scale[k] * double(box.max[k] - box.min[k]));
  }
  const bool prismatic = model.joints[combo.part].type == JointType::Prismatic;
  result.motion_unit = prismatic ? "cm" : "deg";
  for (uint32_t t = 0; t < T; ++t) {
    const double th = p[P::kMotion + t];
    result.part_motion.push_back(prismatic ? 100.0 * th : th * 180.0 / kPi);
  }
  result.interaction_frames = window.frames;
  result.window_source = kWindowNames[size_t(options.window)];
  result.gt_window = window.truth;
  for (uint32_t t = 0; t < T; ++t) {
    result.human_translation_cm.push_back(human.translation_cm[t]);
  }
  result.energy_curve = curves[best];
  result.iterations = options.iterations;
  result.combination_count = uint32_t(C);
  result.seconds = elapsed();
  result.peak_rss_mb = peak_rss_mb();
  result.settings_json = settings_json(options, problem, window.how, fx);
  return result;
}

}  // namespace hoifit
