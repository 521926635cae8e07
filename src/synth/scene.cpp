// Synthetic scenes: drawing a scene and posing its object and person (synth.hpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "hoifit/error.hpp"
#include "hoifit/eval.hpp"
#include "hoifit/human.hpp"
#include "hoifit/primitives.hpp"
#include "hoifit/synth.hpp"
#include "hoifit/synth_cad.hpp"
#include "synth/random.hpp"

namespace hoifit {
using synth::Random;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

uint64_t hash_string(std::string_view s) {  // FNV-1a
  uint64_t h = 0xcbf29ce484222325ull;
  for (const char c : s) h = (h ^ uint8_t(c)) * 0x100000001b3ull;
  return h;
}

// Rounds a value as the text files store it ("%.9f" / "%.6f"), so that the scene holds
// exactly what a reader gets back from 3d_info.txt and jointstate.txt.
double as_written(double value, int decimals) {
  char buffer[512];  // "%.9f" of any double fits (at most 309 digits before the point)
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return std::strtod(buffer, nullptr);
}

Vec3d add(const Vec3d& a, const Vec3d& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3d scaled(double k, const Vec3d& a) { return {k * a[0], k * a[1], k * a[2]}; }
double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const Vec3d& a) { return std::sqrt(dot(a, a)); }
Vec3d to_double(const std::array<float, 3>& a) { return {a[0], a[1], a[2]}; }

Mat3d multiply(const Mat3d& a, const Mat3d& b) {
  Mat3d m{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) m[i][j] += a[i][k] * b[k][j];
  return m;
}
Vec3d transform(const Mat3d& m, const Vec3d& v) {
  return {m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
          m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
          m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2]};
}

// R = Rx(pitch) Ry(yaw) Rz(roll) (REFERENCE.md §2). Positive pitch turns the object's top
// towards the camera (seen from slightly above).
Mat3d euler_rotation(double pitch, double yaw, double roll) {
  return multiply(
      multiply(rotation_about_axis({1, 0, 0}, pitch), rotation_about_axis({0, 1, 0}, yaw)),
      rotation_about_axis({0, 0, 1}, roll));
}

// Per category: a typical real size (width x, height y, depth z; cm), the height of the
// surface it stands on, and the tallest object drawn. An object is drawn at 0.9-1.1 times
// (per axis) the size its model was designed as (synth_model_size_cm: an annotated CAD
// model has the proportions of its object), or this typical size for a model that is not
// one of make_category_models'. A fridge is at most 175 cm tall: a taller one with its door
// open does not fit in the frame (with a margin) at the widest view, 1000 px from
// 300 cm.
struct CategorySetting {
  std::string_view name, prefix;
  Vec3d size_cm;
  double table_cm;
  double max_height_cm = 0;  // 0: no limit
};
constexpr std::array<CategorySetting, 9> kSettings = {{
    {"dishwasher", "b001", {60, 85, 60}, 0},
    {"laptop", "b003", {33, 2, 23}, 75},
    {"microwave", "b004", {50, 30, 38}, 90},
    {"refrigerator", "b005", {70, 180, 70}, 0, 175},
    {"trashcan", "b006", {35, 65, 35}, 0},
    {"washingmachine", "b007", {60, 85, 60}, 0},
    {"oven", "b009", {60, 90, 60}, 0},
    {"storage_revolute", "b008", {80, 100, 45}, 0},
    {"storage_prismatic", "b108", {60, 90, 50}, 0},
}};

const CategorySetting& setting_of(std::string_view category) {
  for (const auto& s : kSettings)
    if (s.name == category) return s;
  throw bad_input("unknown synthetic category \"" + std::string(category) + "\"");
}

double smoothstep(double t) { return t * t * (3.0 - 2.0 * t); }

// The part motion per frame as a fraction of the opening: still, opening, sometimes partly
// closing, still. Returns the first and last interaction frames through `first`/`last`.
std::vector<double> draw_schedule(Random& rng, uint32_t frames, uint32_t& first, uint32_t& last) {
  const uint32_t n = frames;
  uint32_t still = std::max<uint32_t>(1, uint32_t(std::lround(n * rng.uniform(0.1, 0.2))));
  uint32_t open = std::max<uint32_t>(2, uint32_t(std::lround(n * rng.uniform(0.35, 0.45))));
  uint32_t close = 0;
  const bool closes = rng.uniform() < 0.4;
  const double close_to = rng.uniform(0.6, 0.85);
  if (closes && n >= 12) close = std::max<uint32_t>(2, uint32_t(std::lround(n * 0.15)));
  while (still + open + close + 1 > n && open > 1) --open;  // at least one still frame after
  std::vector<double> motion(n, 0.0);
  for (uint32_t i = 0; i < open; ++i) motion[still + i] = smoothstep(double(i + 1) / open);
  for (uint32_t i = 0; i < close; ++i)
    motion[still + open + i] = 1.0 + (close_to - 1.0) * smoothstep(double(i + 1) / close);
  const double end = motion[still + open + close - 1];
  for (uint32_t t = still + open + close; t < n; ++t) motion[t] = end;
  // The hand is on the part from the last still frame (it grabs, then pulls) to the last
  // moving one: the frames t and t+1 of every change, the reference's interaction frames.
  first = still - 1;
  last = still + open + close - 1;
  return motion;
}

// ---- The object frame: the camera frame before R and x (y down, the object's front
// towards -z, centred on the origin). The person is planned there.

// The object in its frame with the part moved by theta (radians or cm).
ObjectPose object_frame_pose(const ArticulatedModel& model, const SynthScene& scene, double theta) {
  ObjectPose pose;
  pose.s = scene.pose.s;
  pose.theta.assign(model.movable_count(), 0.0);
  pose.theta[scene.part] = theta;
  return pose;
}

struct Box {
  Vec3d lo, hi;
};
bool inside(const Box& b, const Vec3d& p, double r) {
  for (int a = 0; a < 3; ++a)
    if (p[a] < b.lo[a] - r || p[a] > b.hi[a] + r) return false;
  return true;
}

// A CAD box in the object frame (F = diag(1, -1, -1) swaps min and max in y and z).
Box object_frame_box(const Aabb& b, const Vec3d& s) {
  return {{s[0] * b.min[0], -s[1] * b.max[1], -s[2] * b.max[2]},
          {s[0] * b.max[0], -s[1] * b.min[1], -s[2] * b.min[2]}};
}
// A part's box at rest.
Box rest_box(const ArticulatedModel& model, const Part& part, const Vec3d& s) {
  return object_frame_box(bounding_box(model, part), s);
}

// The person's floor in the object frame (y down): the object's bottom, or the floor below
// the table it stands on.
double floor_height(const ArticulatedModel& model, const SynthScene& scene) {
  return -double(bounding_box(model).min[1]) * scene.pose.s[1] + scene.table_cm;
}

// The table under a laptop or microwave, in the object frame: from the floor up to the
// object's bottom, 20 cm wider than the object on either side, its front edge 8 cm in
// front of the object's and 60 cm deep at least.
std::optional<Box> table_box(const ArticulatedModel& model, const SynthScene& scene) {
  if (scene.table_cm <= 0) return std::nullopt;
  const Box object = object_frame_box(bounding_box(model), scene.pose.s);
  const double front = object.lo[2] - 8.0;
  return Box{{object.lo[0] - 20.0, object.hi[1], front},
             {object.hi[0] + 20.0, floor_height(model, scene),
              std::max(object.hi[2] + 10.0, front + 60.0)}};
}

// How the moving part moves, in the object frame (pose.hpp's Psi): a rotation about the
// scaled origin and unscaled axis, or a translation along the axis.
struct PartMotion {
  PartMotion(const ArticulatedModel& model, const SynthScene& scene) {
    const Joint& joint = model.joints[scene.part];
    revolute = joint.type == JointType::Revolute;
    axis = cad_to_camera(joint.axis);
    const Vec3d o = cad_to_camera(joint.origin);
    origin = {scene.pose.s[0] * o[0], scene.pose.s[1] * o[1], scene.pose.s[2] * o[2]};
  }
  // A point of the part at rest, with the part moved by theta.
  Vec3d moved(const Vec3d& p, double theta) const {
    return revolute ? add(transform(rotation_about_axis(axis, theta), sub(p, origin)), origin)
                    : add(p, scaled(theta, axis));
  }
  bool revolute = true;
  Vec3d axis{}, origin{};
};

// What the person's body must keep out of: every part's box (the moving one moved), and
// the table under a laptop or microwave.
class Obstacles {
 public:
  Obstacles(const ArticulatedModel& model, const SynthScene& scene) : motion_(model, scene) {
    for (std::size_t k = 0; k < model.parts.size(); ++k) {
      const Box box = rest_box(model, model.parts[k], scene.pose.s);
      if (k == scene.part) {
        moving_ = box;
      } else {
        fixed_.push_back(box);
      }
    }
    if (const auto table = table_box(model, scene)) fixed_.push_back(*table);
  }

  // Whether a ball of the body (centre p, radius r) meets the object, its part moved by theta.
  bool hit(const Vec3d& p, double r, double theta) const {
    for (const Box& b : fixed_)
      if (inside(b, p, r)) return true;
    return inside(moving_, motion_.moved(p, -theta), r);  // in the moving part's rest frame
  }

 private:
  std::vector<Box> fixed_;
  Box moving_{};
  PartMotion motion_;
};

// The balls that stand for the body in that test: at SPIN joints or midway between two
// (thighs, shins, between the heels), radii as fractions of the height. The arms are left
// out: the reaching hand is on the part, and the relaxed one hangs beside the body.
struct BodyBall {
  uint32_t a, b;
  double radius;
};
constexpr std::array<BodyBall, 20> kBodyBalls = {{
    {spin::kHead, spin::kHead, 0.055},
    {spin::kNeck, spin::kNeck, 0.03},
    {spin::kThorax, spin::kThorax, 0.055},
    {spin::kSpine, spin::kSpine, 0.055},
    {spin::kPelvis, spin::kPelvis, 0.055},
    {spin::kRightShoulder, spin::kRightShoulder, 0.03},
    {spin::kLeftShoulder, spin::kLeftShoulder, 0.03},
    {spin::kRightHip, spin::kRightHip, 0.04},
    {spin::kLeftHip, spin::kLeftHip, 0.04},
    {spin::kRightHip, spin::kRightKnee, 0.04},
    {spin::kLeftHip, spin::kLeftKnee, 0.04},
    {spin::kRightKnee, spin::kRightKnee, 0.03},
    {spin::kLeftKnee, spin::kLeftKnee, 0.03},
    {spin::kRightKnee, spin::kRightAnkle, 0.025},
    {spin::kLeftKnee, spin::kLeftAnkle, 0.025},
    {spin::kRightAnkle, spin::kRightAnkle, 0.02},
    {spin::kLeftAnkle, spin::kLeftAnkle, 0.02},
    {spin::kOpRightBigToe, spin::kOpRightBigToe, 0.012},
    {spin::kOpLeftBigToe, spin::kOpLeftBigToe, 0.012},
    {spin::kOpRightHeel, spin::kOpLeftHeel, 0.012},
}};

// ---- Planning where the person stands.

// The opening range of the moving part, in the units jointstate.txt writes (degrees or
// cm): revolute 40-100 degrees, prismatic 20-40 cm, within the joint's limit.
struct MotionRange {
  double lo, hi, step;  // step: the resolution of the reach search
  bool revolute;
  // The largest opening the fit's range term allows (written units): a drawer's 100 x its
  // model-unit limit in cm (the term, as the reference's, compares the offset in cm / 100
  // with the limit unscaled, whatever the object's size); a door's limit.
  double fit_cap;
  double theta(double written) const { return revolute ? written * kDeg : written; }
};

MotionRange motion_range(const Joint& joint, const Vec3d& s) {
  if (joint.type == JointType::Revolute)
    return {40.0, std::min(100.0, joint.upper / kDeg - 1.0), 2.0, true, joint.upper / kDeg};
  // The limit is in model units; in cm it is scaled by s along the axis.
  const Vec3d a = cad_to_camera(joint.axis);
  const double scale = std::sqrt(std::pow(s[0] * a[0], 2) + std::pow(s[1] * a[1], 2) +
                                 std::pow(s[2] * a[2], 2));
  return {20.0, std::min(40.0, 0.95 * joint.upper * scale), 1.0, false, 100.0 * joint.upper};
}

// The motion per frame for an opening of `amplitude` (written units), as jointstate.txt
// stores it, in radians or cm.
std::vector<double> motion_of(const std::vector<double>& unit, double amplitude,
                              const MotionRange& range) {
  std::vector<double> motion(unit.size());
  for (std::size_t t = 0; t < unit.size(); ++t)
    motion[t] = range.theta(as_written(amplitude * unit[t], 6));
  return motion;
}

// The person of the scene in the object frame, standing at `floor`.
PersonPose planned_pose(const SynthScene& scene, const Vec3d& floor,
                        const std::optional<Vec3d>& target) {
  PersonPose p;
  p.height_cm = scene.height_cm;
  p.floor_position_cm = floor;
  p.yaw = scene.facing_jitter;
  p.hand = scene.hand;
  p.palm_target_cm = target;
  return p;
}

// Where the palm goes with the part moved by theta: the contact vertex plus the d3d offset.
Vec3d palm_target(const ArticulatedModel& model, const SynthScene& scene, double theta) {
  return add(pose_vertex(model, object_frame_pose(model, scene, theta), scene.contact_vertex),
             scene.palm_offset_cm);
}

// Finds where the person stands (one place for the whole video: the feet stay planted)
// so that the palm follows the contact over the whole opening and the body keeps clear of
// the object, in the object frame.
class StancePlanner {
 public:
  StancePlanner(const Mannequin& mannequin, const ArticulatedModel& model, const SynthScene& scene)
      : mannequin_(mannequin),
        model_(model),
        scene_(scene),
        floor_y_(floor_height(model, scene)),
        heading_{std::sin(scene.facing_jitter), 0.0, std::cos(scene.facing_jitter)},
        obstacles_(model, scene) {
    // The standing pelvis height and shoulder half-width, from the standing mannequin.
    const PersonSkeleton standing =
        mannequin.pose_skeleton(planned_pose(scene, {0, 0, 0}, std::nullopt));
    standing_pelvis_ = -double(standing.joints[spin::kPelvis][1]);
    shoulder_half_width_ = 0.5 * norm(sub(to_double(standing.joints[spin::kRightShoulder]),
                                          to_double(standing.joints[spin::kLeftShoulder])));
  }

  // The checks of one frame: the palm on the target (when there is one), the body clear of
  // the object with its part at theta. Returns how far the pelvis is below standing (a
  // fraction of the height: how deep the person crouches), or nullopt when a check fails.
  std::optional<double> check(const Vec3d& floor, const std::optional<Vec3d>& target,
                              double theta) const {
    const PersonSkeleton f = mannequin_.pose_skeleton(planned_pose(scene_, floor, target));
    if (target) {
      const Vec3d d = sub(to_double(f.palms[scene_.hand == Hand::Left ? 0 : 1]), *target);
      if (dot(d, d) > kPalmTolerance * kPalmTolerance) return std::nullopt;
    }
    // The facing normal as the method computes it (REFERENCE.md §2) near the heading: the
    // trunk leans little, and the right wrist is in front of it (the normal's sign).
    const std::optional<Vec3d> facing = body_facing_normal(f.joints, BodyJoints{});
    if (!facing || dot(*facing, heading_) < std::cos(kMaxFacing)) return std::nullopt;
    const double h = scene_.height_cm;
    for (const BodyBall& ball : kBodyBalls) {
      const Vec3d c = scaled(0.5, add(to_double(f.joints[ball.a]), to_double(f.joints[ball.b])));
      if (obstacles_.hit(c, ball.radius * h, theta)) return std::nullopt;
    }
    const double pelvis_height = floor[1] - double(f.joints[spin::kPelvis][1]);
    return std::max(0.0, (standing_pelvis_ - pelvis_height) / h);
  }

  struct Candidate {
    Vec3d floor;
    double offset;             // distance from the stance in front of the handle (/ height)
    double reach = -1;         // the opening (written units) the palm follows from here
    std::vector<double> drop;  // the deepest crouch over the path samples up to each one
  };

  // Candidate stances on a grid around the closed part's handle (in front of it and to
  // either side), each walked along the opening in range.step steps up to range.hi for as
  // long as every check passes.
  std::vector<Candidate> walk(const MotionRange& range) const {
    const double h = scene_.height_cm;
    const Vec3d t0 = palm_target(model_, scene_, 0.0);
    const double j = scene_.facing_jitter;
    const Vec3d forward{std::sin(j), 0.0, std::cos(j)}, right{std::cos(j), 0.0, -std::sin(j)};
    const double side = scene_.hand == Hand::Right ? 1.0 : -1.0;
    const int steps = int(std::ceil(range.hi / range.step - 1e-9));
    std::vector<Candidate> out;
    for (int ia = 0; ia <= 20; ++ia) {
      const double ahead = (-0.05 + 0.025 * ia) * h;
      for (int il = -7; il <= 7; ++il) {
        const double lateral = 0.05 * il * h;
        Candidate c;
        // The reaching shoulder in line with the handle, then moved by `lateral`.
        c.floor = add(add(Vec3d{t0[0], floor_y_, t0[2]}, scaled(-ahead, forward)),
                      scaled(-side * shoulder_half_width_ + lateral, right));
        c.offset = std::hypot(lateral / h, std::max(0.0, ahead / h - 0.3));
        if (!check(c.floor, std::nullopt, 0.0)) continue;  // standing there before it grabs
        double worst = 0;
        for (int k = 0; k <= steps; ++k) {
          const double written = std::min(range.hi, k * range.step);
          const double theta = range.theta(written);
          const auto drop = check(c.floor, palm_target(model_, scene_, theta), theta);
          if (!drop) break;
          worst = std::max(worst, *drop);
          c.drop.push_back(worst);
          c.reach = written;
        }
        if (c.reach >= 0) out.push_back(std::move(c));
      }
    }
    return out;
  }

  // Whether the person standing at `floor` passes every check on every frame (holding the
  // part on the interaction frames, relaxed on the others).
  bool verify(const Vec3d& floor, const std::vector<double>& motion,
              const std::vector<bool>& interacting) const {
    for (std::size_t t = 0; t < motion.size(); ++t) {
      std::optional<Vec3d> target;
      if (interacting[t]) target = palm_target(model_, scene_, motion[t]);
      if (!check(floor, target, motion[t])) return false;
    }
    return true;
  }

 private:
  static constexpr double kPalmTolerance = 0.5;     // cm
  static constexpr double kMaxFacing = 28.0 * kDeg;  // facing normal from the heading

  const Mannequin& mannequin_;
  const ArticulatedModel& model_;
  const SynthScene& scene_;
  double floor_y_;
  Vec3d heading_;
  Obstacles obstacles_;
  double standing_pelvis_ = 0, shoulder_half_width_ = 0;  // cm
};

struct PersonPlan {
  double amplitude = 0;  // written units
  Vec3d floor{};
  double cost = 1e30;  // the deepest crouch (/ height) plus half the distance from the
                       // stance in front of the handle
  bool in_range = false;  // the opening is within the range and the checks all pass
};

// Plans the person for the scene's hand and contact: the opening is `drawn` (in [lo, hi])
// mapped into [lo, the largest opening the palm can follow from one place (comfortably,
// where that reaches lo)], and the stance the one with the shallowest crouch, nearest to
// standing in front of the handle, among those that follow that opening on every frame.
constexpr double kComfortableCrouch = 0.05;  // of the height

PersonPlan plan_person(const Mannequin& mannequin, const ArticulatedModel& model,
                       const SynthScene& scene, const MotionRange& range, double drawn,
                       const std::vector<double>& unit) {
  const StancePlanner planner(mannequin, model, scene);
  std::vector<StancePlanner::Candidate> candidates = planner.walk(range);
  PersonPlan plan;
  // The largest opening the palm follows from one place, and the largest it follows
  // without crouching much deeper than for grabbing the closed part (which is preferred:
  // a person opening a door at chest height does not squat to follow it).
  double reach = -1, comfortable = -1;
  for (const auto& c : candidates) {
    reach = std::max(reach, c.reach);
    std::size_t k = 0;
    while (k + 1 < c.drop.size() && c.drop[k + 1] <= c.drop[0] + kComfortableCrouch) ++k;
    comfortable = std::max(comfortable, std::min(range.hi, double(k) * range.step));
  }
  if (reach < 0) {  // no place at all (not seen for the synthetic models): the default one
    plan.floor =
        Mannequin::stance_for_reach(palm_target(model, scene, 0.0), floor_height(model, scene),
                                    scene.facing_jitter, scene.hand, scene.height_cm);
    return plan;
  }
  double top = std::min(range.hi, reach);
  // (A handle that sinks as the part opens, on a bottom-hinged door, is followed down.)
  const double sinks =
      palm_target(model, scene, range.theta(top))[1] - palm_target(model, scene, 0.0)[1];
  if (comfortable >= range.lo && sinks < 0.1 * scene.height_cm) top = std::min(top, comfortable);
  double amplitude = range.hi > range.lo && top >= range.lo
                         ? range.lo + (drawn - range.lo) * (top - range.lo) / (range.hi - range.lo)
                         : top;
  // Within the fit's range too (a chest over 105 cm deep could open a drawer past it); an
  // opening below the cap is drawn as before the cap was added.
  amplitude = std::min(amplitude, range.fit_cap);
  plan.amplitude = amplitude;
  plan.floor = candidates.front().floor;
  for (int attempt = 0; attempt < 4; ++attempt) {
    const std::size_t k = std::size_t(std::ceil(amplitude / range.step - 1e-9));
    std::vector<const StancePlanner::Candidate*> order;
    for (const auto& c : candidates)
      if (c.reach >= amplitude - 1e-9) order.push_back(&c);
    auto cost = [k](const StancePlanner::Candidate* c) {
      return c->drop[std::min(k, c->drop.size() - 1)] + 0.5 * c->offset;
    };
    std::stable_sort(order.begin(), order.end(),
                     [&](const auto* a, const auto* b) { return cost(a) < cost(b); });
    const std::vector<double> motion = motion_of(unit, amplitude, range);
    for (std::size_t i = 0; i < order.size() && i < 8; ++i) {
      if (planner.verify(order[i]->floor, motion, scene.interacting)) {
        plan.amplitude = amplitude;
        plan.floor = order[i]->floor;
        plan.cost = cost(order[i]);
        plan.in_range = amplitude >= range.lo - 1e-9;
        return plan;
      }
    }
    amplitude = std::max(0.0, amplitude - range.step);
  }
  return plan;
}

// ---- The camera.

// The rectangle of image-centre offsets (a, b) for which every point lands inside the
// frame with the given margin, the object's centre at x = (a d, b d, d).
struct OffsetBox {
  double a_lo = -1e30, a_hi = 1e30, b_lo = -1e30, b_hi = 1e30;
  bool empty() const { return a_lo > a_hi || b_lo > b_hi; }
  void keep(double u_lo, double u_hi, double v_lo, double v_hi, const Vec3d& q, double d,
            double f) {
    const double z = q[2] + d;
    if (z <= 1.0) {
      a_lo = b_lo = 1e30;  // behind the camera
      return;
    }
    a_lo = std::max(a_lo, (u_lo * z / f - q[0]) / d);
    a_hi = std::min(a_hi, (u_hi * z / f - q[0]) / d);
    b_lo = std::max(b_lo, (v_lo * z / f - q[1]) / d);
    b_hi = std::min(b_hi, (v_hi * z / f - q[1]) / d);
  }
};

OffsetBox offsets_in_frame(const std::vector<Vec3d>& rotated, double d, double f, double margin) {
  const double cx = kSynthWidth / 2.0, cy = kSynthHeight / 2.0;
  OffsetBox box;
  for (const Vec3d& q : rotated)
    box.keep(margin - cx, kSynthWidth - margin - cx, margin - cy, kSynthHeight - margin - cy, q, d,
             f);
  return box;
}

// Where the person stands, and how far the part opens: planned for either hand, with
// the drawn contact or, when the palm cannot follow the range's least opening from any
// place, the part's next contact that it can; the hand whose plan crouches less and
// stands nearer to the handle wins (the drawn one when about equal).
void plan_scene_person(const ArticulatedModel& model, const Mannequin& mannequin, Hand drawn_hand,
                       uint32_t contact_pick, const MotionRange& range, double drawn,
                       const std::vector<double>& unit, SynthScene& scene) {
  const auto& contacts = model.parts[scene.part].contacts;
  PersonPlan plan;
  SynthScene best = scene;
  bool none = true;
  for (const Hand hand : {drawn_hand, drawn_hand == Hand::Left ? Hand::Right : Hand::Left}) {
    SynthScene trial = scene;
    trial.hand = hand;
    for (std::size_t i = 0; i < contacts.size(); ++i) {
      trial.contact_vertex = contacts[(contact_pick + i) % contacts.size()];
      const PersonPlan p = plan_person(mannequin, model, trial, range, drawn, unit);
      const bool better = p.in_range != plan.in_range ? p.in_range
                          : p.in_range                ? p.cost < plan.cost - 0.02
                                                      : p.amplitude > plan.amplitude;
      if (none || better) {
        best = trial;
        plan = p;
        none = false;
      }
      if (p.in_range) break;
    }
  }
  scene.hand = best.hand;
  scene.contact_vertex = best.contact_vertex;
  scene.motion = motion_of(unit, plan.amplitude, range);
  scene.stance_cm.assign(unit.size(), plan.floor);
}

// The camera: the object 150-300 cm away (its centre's depth), turned within +-60 degrees
// of facing the camera with a small pitch and roll, the focal length 1000-1500 px: drawn
// until the object (on every frame, with a margin) and the person's upper body are in the
// frame, the object's image position then drawn within what that leaves. Tall objects
// need many draws (later draws take wider views); when none fits both, the object alone,
// and the person as near to the frame as that allows.
int place_camera(const ArticulatedModel& model, const Mannequin& mannequin, Random& rng,
                 SynthScene& scene) {
  const auto frames = uint32_t(scene.motion.size());
  // In the object frame: every vertex on the first frame, the moving part's whenever it
  // moved; the person's head, shoulders, arms and pelvis on every frame.
  const Part& moving = model.parts[scene.part];
  std::vector<Vec3d> object_points, person_points, torso_points;
  for (uint32_t t = 0; t < frames; ++t) {
    if (t > 0 && scene.motion[t] == scene.motion[t - 1]) continue;
    const std::vector<float> v =
        pose_vertices(model, object_frame_pose(model, scene, scene.motion[t]));
    const uint32_t begin = t == 0 ? 0 : moving.vertex_begin;
    const uint32_t end = t == 0 ? uint32_t(model.vertices.size()) : moving.vertex_end;
    for (uint32_t i = begin; i < end; ++i)
      object_points.push_back({v[3 * i], v[3 * i + 1], v[3 * i + 2]});
  }
  for (uint32_t t = 0; t < frames; ++t) {
    std::optional<Vec3d> target;
    if (scene.interacting[t]) target = palm_target(model, scene, scene.motion[t]);
    const PersonSkeleton f =
        mannequin.pose_skeleton(planned_pose(scene, scene.stance_cm[t], target));
    for (const uint32_t j : {spin::kHeadTop, spin::kHead, spin::kRightShoulder,
                             spin::kLeftShoulder, spin::kRightElbow, spin::kLeftElbow,
                             spin::kRightWrist, spin::kLeftWrist, spin::kPelvis})
      person_points.push_back(to_double(f.joints[j]));
    for (const auto& palm : f.palms) person_points.push_back(to_double(palm));
    for (const uint32_t j : {spin::kHead, spin::kRightShoulder, spin::kLeftShoulder,
                             spin::kRightHip, spin::kLeftHip})
      torso_points.push_back(to_double(f.joints[j]));
  }
  constexpr double kObjectMargin = 24.0, kPersonMargin = 8.0;  // pixels
  constexpr double kNear = 150.0, kFar = 300.0;                // cm
  constexpr int kAttempts = 64;
  struct Placement {
    double pitch = 0, yaw = 0, roll = 0, focal = 1000, depth = kFar, a = 0, b = 0;
    int fit = -1;             // 2: object and person in the frame, 1: the object, 0: neither
    double shortfall = 1e30;  // for fit 0: by how much the object's offsets overlap
    double occlusion = 1;     // for fit 2: the share of the object's box the trunk covers
  };
  // The share of the object's image box that the box of the person's trunk covers.
  auto occlusion = [](const std::vector<Vec3d>& object, const std::vector<Vec3d>& trunk,
                      const Mat3d& r, const Placement& p) {
    auto image_box = [&](const std::vector<Vec3d>& points, bool rotate) {
      std::array<double, 4> b{1e30, -1e30, 1e30, -1e30};
      for (const Vec3d& q0 : points) {
        const Vec3d q = rotate ? transform(r, q0) : q0;
        const double z = q[2] + p.depth;
        const double u = p.focal * (q[0] + p.a * p.depth) / z;
        const double v = p.focal * (q[1] + p.b * p.depth) / z;
        b = {std::min(b[0], u), std::max(b[1], u), std::min(b[2], v), std::max(b[3], v)};
      }
      return b;
    };
    const auto o = image_box(object, false), t = image_box(trunk, true);
    const double w = std::max(0.0, std::min(o[1], t[1]) - std::max(o[0], t[0]));
    const double h = std::max(0.0, std::min(o[3], t[3]) - std::max(o[2], t[2]));
    return w * h / std::max(1e-9, (o[1] - o[0]) * (o[3] - o[2]));
  };
  constexpr double kOcclusion = 0.4;
  Placement chosen;
  // (Up to 4 times as many draws while the object does not fit at all.)
  for (int attempt = 0; attempt < (chosen.fit < 1 ? 4 * kAttempts : kAttempts) &&
                        (chosen.fit < 2 || chosen.occlusion > kOcclusion);
       ++attempt) {
    Placement p;
    p.pitch = as_written(rng.uniform(0.05, 0.25), 9);
    p.yaw = as_written(rng.uniform(-60, 60) * kDeg, 9);
    p.roll = as_written(rng.uniform(-0.05, 0.05), 9);
    p.focal = rng.uniform(
        1000, attempt < 8 ? 1500 : attempt < 16 ? 1250 : attempt < 24 ? 1100 : 1000);
    const Mat3d r = euler_rotation(p.pitch, p.yaw, p.roll);
    std::vector<Vec3d> object, person;
    for (const Vec3d& q : object_points) object.push_back(transform(r, q));
    for (const Vec3d& q : person_points) person.push_back(transform(r, q));
    // The offsets at depth d that keep the object in the frame, and those that keep the
    // person in it too.
    auto offsets = [&](double d) {
      const OffsetBox o = offsets_in_frame(object, d, p.focal, kObjectMargin);
      OffsetBox q = offsets_in_frame(person, d, p.focal, kPersonMargin);
      q.a_lo = std::max(q.a_lo, o.a_lo);
      q.a_hi = std::min(q.a_hi, o.a_hi);
      q.b_lo = std::max(q.b_lo, o.b_lo);
      q.b_hi = std::min(q.b_hi, o.b_hi);
      return std::pair{o, q};
    };
    // Farther is smaller in the frame: the nearest depth that fits, by bisection, then a
    // depth drawn between it and the farthest.
    auto nearest = [&](bool with_person) {
      double lo = kNear, hi = kFar;
      for (int i = 0; i < 7; ++i) {
        const double mid = 0.5 * (lo + hi);
        const auto [o, q] = offsets(mid);
        if ((with_person ? q : o).empty()) {
          lo = mid;
        } else {
          hi = mid;
        }
      }
      return offsets(lo).first.empty() ? hi : lo;
    };
    const auto [far_object, far_both] = offsets(kFar);
    if (far_object.empty()) {
      const double shortfall = std::max(0.0, far_object.a_lo - far_object.a_hi) +
                               std::max(0.0, far_object.b_lo - far_object.b_hi);
      if (chosen.fit <= 0 && shortfall < chosen.shortfall) {
        chosen = p;
        chosen.fit = 0;
        chosen.shortfall = shortfall;
        chosen.a = 0.5 * (far_object.a_lo + far_object.a_hi);  // centred
        chosen.b = 0.5 * (far_object.b_lo + far_object.b_hi);
      }
      continue;
    }
    const bool both = !far_both.empty();
    if (!both && chosen.fit >= 1) continue;
    p.depth = rng.uniform(nearest(both), kFar);
    auto [o, q] = offsets(p.depth);
    if ((both ? q : o).empty()) {  // not quite monotonic: the farthest depth, which fits
      p.depth = kFar;
      o = far_object;
      q = far_both;
    }
    if (both) {
      p.a = rng.uniform(q.a_lo, q.a_hi);
      p.b = rng.uniform(q.b_lo, q.b_hi);
      p.fit = 2;
      p.occlusion = occlusion(object, torso_points, r, p);
      if (chosen.fit == 2 && p.occlusion >= chosen.occlusion) continue;
    } else {
      // The object in the frame, the person as near to it as that allows.
      const OffsetBox person_box = offsets_in_frame(person, p.depth, p.focal, kPersonMargin);
      p.a = std::clamp(0.5 * (person_box.a_lo + person_box.a_hi), o.a_lo, o.a_hi);
      p.b = std::clamp(0.5 * (person_box.b_lo + person_box.b_hi), o.b_lo, o.b_hi);
      p.fit = 1;
    }
    chosen = p;
  }
  scene.pitch = chosen.pitch;
  scene.yaw = chosen.yaw;
  scene.roll = chosen.roll;
  scene.pose.r6 = rotation_6d_from_matrix(euler_rotation(chosen.pitch, chosen.yaw, chosen.roll));
  scene.focal = as_written(chosen.focal, 9);
  Vec3d x{chosen.a * chosen.depth, chosen.b * chosen.depth, chosen.depth};
  for (auto& c : x) c = 100.0 * as_written(c / 100.0, 9);  // metres in 3d_info.txt
  scene.pose.x = x;
  return chosen.fit;
}


}  // namespace

std::string_view synth_video_prefix(std::string_view category) {
  return setting_of(category).prefix;
}

std::string synth_cad_numeric_id(std::string_view category, uint32_t model_index) {
  const auto& categories = synth_categories();
  const auto it = std::find(categories.begin(), categories.end(), category);
  if (it == categories.end())
    throw bad_input("unknown synthetic category \"" + std::string(category) + "\"");
  return std::to_string(1000 * (uint32_t(it - categories.begin()) + 1) + model_index + 1);
}

SynthScene make_synth_scene(const std::vector<ArticulatedModel>& models,
                            std::string_view category, uint32_t video_index,
                            const SynthOptions& options) {
  const CategorySetting& setting = setting_of(category);
  if (models.empty()) throw bad_input("no models for category \"" + std::string(category) + "\"");
  const bool noisy = options.preset == SynthPreset::D3d;
  Random rng(options.seed ^ hash_string(category) ^
             (uint64_t(video_index + 1) * 0xD1B54A32D192ED03ull));

  SynthScene scene;
  scene.category = std::string(category);
  char number[16];
  std::snprintf(number, sizeof number, "%04u", video_index + 1);
  scene.video_name = std::string(setting.prefix) + "-" + number;

  // Model, part, hand, contact vertex.
  scene.model_index = rng.below(uint32_t(models.size()));
  if (options.model_index) {
    if (*options.model_index >= models.size())
      throw bad_input("synthetic " + std::string(category) + " model " +
                      std::to_string(*options.model_index) + " does not exist");
    scene.model_index = *options.model_index;
  }
  const ArticulatedModel& model = models[scene.model_index];
  if (model.movable_count() == 0) throw bad_input("model " + model.id + " has no movable part");
  // The moving part: one of the joint type the category's motion is measured in (cm for
  // storage_prismatic, degrees elsewhere: motion_unit_of, as eval scores it). A fridge's
  // freezer drawer stays in the library, a part the search may choose, but never moves.
  const JointType moves =
      motion_unit_of(category) == "cm" ? JointType::Prismatic : JointType::Revolute;
  const char* moves_name = moves == JointType::Prismatic ? "sliding" : "hinged";
  std::vector<uint32_t> movable;
  for (uint32_t k = 0; k < model.movable_count(); ++k)
    if (model.joints[k].type == moves) movable.push_back(k);
  if (movable.empty())
    throw bad_input("model " + model.id + " has no " + moves_name + " part for " +
                    std::string(category));
  scene.part = movable[rng.below(uint32_t(movable.size()))];
  if (options.part) {
    if (*options.part >= model.movable_count())
      throw bad_input("model " + model.id + " has no movable part " +
                      std::to_string(*options.part));
    if (model.joints[*options.part].type != moves)
      throw bad_input("model " + model.id + " part " + std::to_string(*options.part) + " is not " +
                      moves_name + ", as " + std::string(category) +
                      "'s moving part must be (its motion is in " +
                      std::string(motion_unit_of(category)) + ")");
    scene.part = *options.part;
  }
  scene.hand = rng.uniform() < 0.5 ? Hand::Left : Hand::Right;
  const auto& contacts = model.parts[scene.part].contacts;
  if (contacts.empty()) throw bad_input("model " + model.id + " part has no contact vertex");
  const uint32_t contact_pick = rng.below(uint32_t(contacts.size()));
  scene.contact_vertex = contacts[contact_pick];

  // Size (the orientation comes with the camera, below).
  scene.table_cm = setting.table_cm;
  Vec3d size{};
  const std::optional<std::array<double, 3>> designed = synth_model_size_cm(model.id);
  for (int a = 0; a < 3; ++a) {
    size[a] = (designed ? (*designed)[a] : setting.size_cm[a]) * rng.uniform(0.9, 1.1);
  }
  if (setting.max_height_cm > 0) size[1] = std::min(size[1], setting.max_height_cm);
  scene.pose.theta.assign(model.movable_count(), 0.0);

  // The schedule of the part motion and the opening drawn in the range.
  const Joint& joint = model.joints[scene.part];
  const uint32_t frames = options.frames ? options.frames : 20 + rng.below(21);
  // The schedule has a still first frame and at least one moving frame after it.
  if (frames < 2) {
    throw bad_input("synthetic videos need at least 2 frames, not " + std::to_string(frames));
  }
  uint32_t first = 0, last = 0;
  const std::vector<double> unit = draw_schedule(rng, frames, first, last);
  scene.interacting.assign(frames, false);
  for (uint32_t t = first; t <= last; ++t) scene.interacting[t] = true;
  const double drawn_fraction = rng.uniform();  // where the opening lies in its range

  // The person.
  scene.height_cm = noisy ? rng.uniform(155, 190) : 175.0;
  scene.detected.assign(frames, true);
  if (noisy) {
    const double r = rng.uniform(3, 8);
    Vec3d d{rng.normal(), rng.normal(), rng.normal()};
    const double n = norm(d) + 1e-12;
    for (int a = 0; a < 3; ++a) scene.palm_offset_cm[a] = r * d[a] / n;
    scene.facing_jitter = rng.normal() * 10.0 * kDeg;
    scene.vertex_noise_px = 3.0;
    scene.mask_flip_probability = 0.3;
    if (rng.uniform() < 0.5) scene.detected[rng.below(frames)] = false;
  }

  // The person's plan, then the camera. An object that fits in no frame in the issue's
  // ranges (a fridge whose door opens towards the camera: not seen in the tests' scenes,
  // about 1 in 60 fridges otherwise) is made 4 % smaller and planned again, up to 3 times.
  const Mannequin mannequin;
  const Aabb box = bounding_box(model);
  const Hand drawn_hand = scene.hand;
  for (int shrink = 0;; ++shrink) {
    for (int a = 0; a < 3; ++a) {
      scene.dimensions_cm[a] = as_written(size[a] * std::pow(0.96, shrink), 9);
      scene.pose.s[a] = scene.dimensions_cm[a] / double(box.max[a] - box.min[a]);
    }
    const MotionRange range = motion_range(joint, scene.pose.s);
    const double drawn = range.lo + drawn_fraction * (range.hi - range.lo);
    plan_scene_person(model, mannequin, drawn_hand, contact_pick, range, drawn, unit, scene);
    if (place_camera(model, mannequin, rng, scene) >= 1 || shrink == 3) break;
  }

  scene.noise_seed = rng.next();
  return scene;
}

SimpleMesh synth_table_mesh(const ArticulatedModel& model, const SynthScene& scene) {
  SimpleMesh out;
  const std::optional<Box> table = table_box(model, scene);
  if (!table) return out;
  const Mat3d rotation = rotation_from_6d(scene.pose.r6);
  auto add_box = [&](const Vec3d& lo, const Vec3d& hi) {
    const SimpleMesh box =
        make_box(float(hi[0] - lo[0]), float(hi[1] - lo[1]), float(hi[2] - lo[2]), 1);
    const auto base = uint32_t(out.vertices.size());
    for (const auto& v : box.vertices) {
      const Vec3d local{0.5 * (lo[0] + hi[0]) + v[0], 0.5 * (lo[1] + hi[1]) + v[1],
                        0.5 * (lo[2] + hi[2]) + v[2]};
      const Vec3d p = add(transform(rotation, local), scene.pose.x);
      out.vertices.push_back({float(p[0]), float(p[1]), float(p[2])});
    }
    for (const auto& t : box.triangles)
      out.triangles.push_back({base + t[0], base + t[1], base + t[2]});
  };
  // A 3 cm top (y grows downwards: from the object's bottom) on four 5 cm legs.
  const Vec3d& lo = table->lo;
  const Vec3d& hi = table->hi;
  constexpr double kTop = 3.0, kLeg = 5.0;
  add_box(lo, {hi[0], lo[1] + kTop, hi[2]});
  for (const double x : {lo[0], hi[0] - kLeg})
    for (const double z : {lo[2], hi[2] - kLeg})
      add_box({x, lo[1] + kTop, z}, {x + kLeg, hi[1], z + kLeg});
  return out;
}

ObjectPose synth_object_pose(const ArticulatedModel& model, const SynthScene& scene,
                             std::size_t frame) {
  ObjectPose pose = scene.pose;
  pose.theta.assign(model.movable_count(), 0.0);
  pose.theta[scene.part] = scene.motion.at(frame);
  return pose;
}

PersonPose synth_person_pose(const ArticulatedModel& model, const SynthScene& scene,
                             std::size_t frame) {
  // The planned pose (object frame) turned by R and moved by x: the stance, the heading
  // (made perpendicular to the floor's up by the mannequin: the yaw is chosen so that this
  // gives R times the planned heading exactly), the palm on the contact vertex plus the
  // d3d offset while holding.
  const Mat3d rotation = rotation_from_6d(scene.pose.r6);
  PersonPose person;
  person.height_cm = scene.height_cm;
  person.hand = scene.hand;
  person.floor_position_cm = add(transform(rotation, scene.stance_cm.at(frame)), scene.pose.x);
  person.up = transform(rotation, {0.0, -1.0, 0.0});
  const Vec3d heading =
      transform(rotation, {std::sin(scene.facing_jitter), 0.0, std::cos(scene.facing_jitter)});
  const Vec3d level = sub(heading, scaled(heading[1] / person.up[1], person.up));
  person.yaw = std::atan2(level[0], level[2]);
  if (scene.interacting.at(frame)) {
    const Vec3d contact =
        pose_vertex(model, synth_object_pose(model, scene, frame), scene.contact_vertex);
    person.palm_target_cm = add(contact, transform(rotation, scene.palm_offset_cm));
  }
  return person;
}

}  // namespace hoifit
