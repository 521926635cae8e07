// The procedural person: a mannequin of rigid ellipsoids and capsules on a 49-joint SPIN
// skeleton, posed by analytic two-bone IK (see synth_person.hpp for the conventions).
#include <algorithm>
#include <cmath>
#include <charconv>
#include <limits>
#include <numbers>
#include <string>

#include "hoifit/error.hpp"
#include "hoifit/primitives.hpp"
#include "hoifit/synth_person.hpp"

namespace hoifit {
namespace {

struct Vec {
  double x = 0, y = 0, z = 0;
};
Vec operator+(Vec a, Vec b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec operator-(Vec a, Vec b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec operator*(double s, Vec a) { return {s * a.x, s * a.y, s * a.z}; }
double dot(Vec a, Vec b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec cross(Vec a, Vec b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
double norm(Vec a) { return std::sqrt(dot(a, a)); }
Vec normalized(Vec a) { return (1.0 / norm(a)) * a; }
Vec to_vec(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }
std::array<float, 3> to_float(Vec a) {
  return {static_cast<float>(a.x), static_cast<float>(a.y), static_cast<float>(a.z)};
}

// The component of `v` perpendicular to the unit vector `u`, normalised; `fallback` (also
// made perpendicular) where that is degenerate.
Vec perpendicular_direction(Vec v, Vec u, Vec fallback) {
  Vec p = v - dot(v, u) * u;
  if (norm(p) < 1e-9) p = fallback - dot(fallback, u) * u;
  if (norm(p) < 1e-9) p = cross(u, Vec{1, 0, 0});
  if (norm(p) < 1e-9) p = cross(u, Vec{0, 1, 0});
  return normalized(p);
}

// ---- Proportions, as fractions of the height (after Drillis & Contini's segment tables).
// Body-local coordinates are (right, up, forward); "up" is measured from the floor.
constexpr double kAnkleHeight = 0.039;
constexpr double kShinLength = 0.246;                                     // ankle to knee
constexpr double kThighLength = 0.245;                                    // knee to hip
constexpr double kHipHeight = kAnkleHeight + kShinLength + kThighLength;  // 0.530
constexpr double kHipHalfWidth = 0.055;  // hip joint centres (and ankles) from the midline
constexpr double kShoulderHeight = 0.818;
constexpr double kShoulderHalfWidth = 0.115;
constexpr double kUpperArmLength = 0.186;
constexpr double kForearmLength = 0.146;
constexpr double kHandHalfLength = 0.054;     // the hand ellipsoid's centre from the wrist
constexpr double kHandHalfThickness = 0.009;  // the palm vertex from the hand's axis
constexpr double kHandHalfWidth = 0.024;
// Elbow to palm vertex (the palm is rigid with the forearm).
const double kElbowToPalm = std::hypot(kForearmLength + kHandHalfLength, kHandHalfThickness);

// The deepest crouch (the pelvis lowered by this fraction of the height: a deep squat, the
// knees bent to about 40 degrees) and the largest forward lean of the trunk. The lean stays
// below 30 degrees so that the facing normal (REFERENCE.md §2: the trunk's normal) stays
// within 30 degrees of the heading; a low target is reached by bending the knees.
constexpr double kMaxCrouch = 0.38;
constexpr double kMaxLean = 25.0 * std::numbers::pi / 180.0;
constexpr double kCrouchBack = 0.3;    // the pelvis moves back by this fraction of the crouch
constexpr double kReachMargin = 0.98;  // crouch/lean until the target is this close

// ---- Body parts. Each is a unit sphere (make_uv_sphere, pole on +y) mapped to an
// ellipsoid (semi-axes a) or a capsule (radius r0 at local y = 0, r1 at y = length) in its
// bone's frame; all sizes are fractions of the height.
enum PartId {
  kHeadPart,
  kNeckPart,
  kChestPart,
  kAbdomenPart,
  kPelvisPart,
  kRightUpperArm,
  kRightForearm,
  kRightHand,
  kLeftUpperArm,
  kLeftForearm,
  kLeftHand,
  kRightThigh,
  kRightShin,
  kRightFoot,
  kLeftThigh,
  kLeftShin,
  kLeftFoot,
  kPartCount
};

struct PartShape {
  bool capsule;
  std::uint32_t segments, rings;  // rings odd for capsules (no ring on the equator)
  double ax, ay, az;              // ellipsoid semi-axes, or capsule r0, r1, length
};

PartShape part_shape(int part) {
  switch (part) {
    case kHeadPart: return {false, 24, 15, 0.045, 0.065, 0.058};
    case kNeckPart: return {true, 16, 9, 0.030, 0.028, 0.080};
    case kChestPart: return {false, 28, 15, 0.100, 0.100, 0.064};
    case kAbdomenPart: return {false, 28, 13, 0.082, 0.085, 0.058};
    case kPelvisPart: return {false, 28, 13, 0.098, 0.070, 0.064};
    case kRightUpperArm:
    case kLeftUpperArm: return {true, 16, 11, 0.030, 0.025, kUpperArmLength};
    case kRightForearm:
    case kLeftForearm: return {true, 16, 11, 0.024, 0.018, kForearmLength};
    case kRightHand:
    case kLeftHand:  // x along the hand, y the palm normal, z across
      return {false, 16, 9, kHandHalfLength, kHandHalfThickness, kHandHalfWidth};
    case kRightThigh:
    case kLeftThigh: return {true, 20, 13, 0.052, 0.036, kThighLength};
    case kRightShin:
    case kLeftShin: return {true, 20, 13, 0.034, 0.021, kShinLength};
    default:  // feet: x across, y up, z along
      return {false, 16, 11, 0.030, 0.022, 0.076};
  }
}

// Centres of the trunk parts in upper-body coordinates (right, up, forward) relative to the
// pelvis joint, and the foot centre relative to the ankle's floor point.
constexpr double kHeadCentre[3] = {0.0, 0.935 - kHipHeight, 0.010};
constexpr double kNeckBase[3] = {0.0, 0.800 - kHipHeight, -0.005};
constexpr double kChestCentre[3] = {0.0, 0.730 - kHipHeight, 0.0};
constexpr double kAbdomenCentre[3] = {0.0, 0.620 - kHipHeight, 0.005};
constexpr double kPelvisCentre[3] = {0.0, 0.535 - kHipHeight, -0.005};
constexpr double kFootCentreForward = 0.041;

// A bone's frame in the camera frame: origin in cm, right-handed unit axes.
struct BoneFrame {
  Vec origin, ex, ey, ez;
};

BoneFrame frame_from_axes(Vec origin, Vec ex, Vec ey) { return {origin, ex, ey, cross(ex, ey)}; }
// A frame whose y axis is `axis`; the other two are any (capsules are round).
BoneFrame frame_along(Vec origin, Vec axis, Vec hint) {
  const Vec ey = normalized(axis);
  const Vec ex = perpendicular_direction(hint, ey, Vec{0, 0, 1});
  return {origin, ex, ey, cross(ex, ey)};
}

// Two-bone IK: the middle joint of a chain from `root` with lengths l1, l2 whose end
// reaches `goal` (the end is pulled onto the reachable shell when the goal is too far or
// too near), bending toward `pole`. Returns the middle joint; `end` gets the end point.
Vec solve_two_bone(Vec root, Vec goal, double l1, double l2, Vec pole, Vec fallback_dir, Vec* end) {
  Vec to_goal = goal - root;
  double d = norm(to_goal);
  const Vec u = d > 1e-9 ? (1.0 / d) * to_goal : normalized(fallback_dir);
  d = std::clamp(d, std::abs(l1 - l2) + 1e-9, l1 + l2);
  const double cos_b = std::clamp((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d), -1.0, 1.0);
  const double sin_b = std::sqrt(std::max(0.0, 1.0 - cos_b * cos_b));
  const Vec p = perpendicular_direction(pole, u, fallback_dir);
  *end = root + d * u;
  return root + l1 * (cos_b * u + sin_b * p);
}

// Everything the posing computes: joints and the bone frame of every part.
struct Skeleton {
  std::array<Vec, spin::kJointCount> joints;
  std::array<BoneFrame, kPartCount> frames;
};

// The person's horizontal frame on the floor.
struct Stance {
  Vec floor, right, up, forward;
  Vec at(double r, double h, double f, double height) const {
    return floor + height * (r * right + h * up + f * forward);
  }
};

// The stance for a floor whose upward normal is `up` (camera -y for a level camera): the
// heading (sin yaw, 0, cos yaw) made perpendicular to up, and right = heading x up.
Stance make_stance(const std::array<double, 3>& floor, double yaw,
                   const std::array<double, 3>& up = {0, -1, 0}) {
  const Vec u = normalized(to_vec(up));
  const Vec forward =
      perpendicular_direction(Vec{std::sin(yaw), 0, std::cos(yaw)}, u, Vec{0, 0, 1});
  return {to_vec(floor), cross(forward, u), u, forward};
}

// A posture: the pelvis lowered by `crouch` (a fraction of the height; it also moves back
// by kCrouchBack of that, the knees bending over the planted feet) and the trunk leaned
// forward about it by `lean` radians.
struct Posture {
  double crouch = 0, lean = 0;
};

// The upper body (everything above the hips) of a posture.
struct UpperBody {
  Vec pelvis, right, up, forward;  // leaned axes
  Vec at(double r, double h, double f, double height) const {
    return pelvis + height * (r * right + h * up + f * forward);
  }
};

Vec pelvis_of(const Stance& st, double height, double crouch) {
  return st.at(0.0, kHipHeight - crouch, -kCrouchBack * crouch, height);
}

UpperBody upper_body(const Stance& st, double height, Posture posture) {
  UpperBody ub;
  ub.pelvis = pelvis_of(st, height, posture.crouch);
  ub.right = st.right;
  ub.up = std::cos(posture.lean) * st.up + std::sin(posture.lean) * st.forward;
  ub.forward = std::cos(posture.lean) * st.forward - std::sin(posture.lean) * st.up;
  return ub;
}

double side_sign(Hand hand) { return hand == Hand::Right ? 1.0 : -1.0; }

Vec shoulder_of(const UpperBody& ub, Hand hand, double height) {
  return ub.at(side_sign(hand) * kShoulderHalfWidth, kShoulderHeight - kHipHeight, 0.0, height);
}

// The posture of least effort, crouch / kMaxCrouch + 0.5 lean / kMaxLean (bending forward
// comes before squatting), that brings `target` within the reach margin of the shoulder:
// crouches on a fine grid, for each the least lean in closed form. When none does, the
// posture that brings the shoulder nearest to the target.
Posture choose_posture(const Stance& st, double height, Hand hand, Vec target) {
  const double reach = kReachMargin * height * (kUpperArmLength + kElbowToPalm);
  const double trunk = (kShoulderHeight - kHipHeight) * height;  // pelvis to shoulder line
  const double cos_max = std::cos(kMaxLean), sin_max = std::sin(kMaxLean);
  constexpr int kSteps = 76;
  Posture best, nearest;
  double best_cost = std::numeric_limits<double>::infinity();
  double nearest_distance2 = best_cost;
  for (int k = 0; k <= kSteps; ++k) {
    const double crouch = kMaxCrouch * k / kSteps;
    if (crouch / kMaxCrouch >= best_cost) break;  // no deeper crouch costs less
    // The shoulder is base + trunk (cos(lean) up + sin(lean) forward); with d = target -
    // base = du up + df forward + ..., |target - shoulder|^2 = |d|^2 + trunk^2 -
    // 2 trunk (du cos(lean) + df sin(lean)).
    const Vec base = pelvis_of(st, height, crouch) +
                     (side_sign(hand) * kShoulderHalfWidth * height) * st.right;
    const Vec d = target - base;
    const double du = dot(d, st.up), df = dot(d, st.forward);
    const double d2 = dot(d, d) + trunk * trunk;
    // The lean in [0, kMaxLean] nearest to d's direction (alpha = atan2(df, du)).
    double lean_near = 0.0, along = du;
    if (df >= 0.0 && sin_max * du - cos_max * df >= 0.0) {
      lean_near = std::atan2(df, du);
      along = std::hypot(du, df);
    } else if (df >= 0.0) {
      lean_near = kMaxLean;
      along = du * cos_max + df * sin_max;
    }
    if (d2 - 2.0 * trunk * along < nearest_distance2) {
      nearest_distance2 = d2 - 2.0 * trunk * along;
      nearest = {crouch, lean_near};
    }
    // Reached where du cos(lean) + df sin(lean) >= K: at lean 0, or from the least lean on.
    const double K = (d2 - reach * reach) / (2.0 * trunk);
    double lean = 0.0;
    if (du < K) {
      const double rho = std::hypot(du, df);
      if (K > rho) continue;
      lean = std::atan2(df, du) - std::acos(K / rho);
      if (lean < 0.0 || lean > kMaxLean) continue;
    }
    const double cost = crouch / kMaxCrouch + 0.5 * lean / kMaxLean;
    if (cost < best_cost) {
      best_cost = cost;
      best = {crouch, lean};
    }
  }
  return std::isfinite(best_cost) ? best : nearest;
}

// Poses one arm so that its palm vertex is at `palm_goal` (or as near as the arm allows).
void pose_arm(const Stance& st, const UpperBody& ub, double height, Hand hand, Vec palm_goal,
              Skeleton* sk) {
  const double side = side_sign(hand);
  const Vec shoulder = shoulder_of(ub, hand, height);
  const double l1 = kUpperArmLength * height, l2 = kElbowToPalm * height;
  const Vec pole = (-1.0) * st.up + (0.6 * side) * st.right - 0.5 * st.forward;
  Vec palm;
  const Vec elbow = solve_two_bone(shoulder, palm_goal, l1, l2, pole, (-1.0) * st.up, &palm);
  // The forearm direction d and the palm normal n, perpendicular, such that
  // elbow + A d + t n = palm (A along the forearm and hand, t the palm's offset).
  const double a = (kForearmLength + kHandHalfLength) * height;
  const double t = kHandHalfThickness * height;
  const Vec v = normalized(palm - elbow);
  const Vec palm_pref = (-side) * st.right;  // palm turned towards the body's midline
  const Vec w = perpendicular_direction(palm_pref, v, (-1.0) * st.forward);
  const double len = std::hypot(a, t);
  const Vec d = (a / len) * v - (t / len) * w;
  const Vec n = (t / len) * v + (a / len) * w;
  const Vec wrist = elbow + (kForearmLength * height) * d;

  const bool right = hand == Hand::Right;
  sk->frames[right ? kRightUpperArm : kLeftUpperArm] = frame_along(shoulder, elbow - shoulder, n);
  sk->frames[right ? kRightForearm : kLeftForearm] = frame_from_axes(elbow, n, d);
  sk->frames[right ? kRightHand : kLeftHand] =
      frame_from_axes(wrist + (kHandHalfLength * height) * d, d, n);
  using namespace spin;
  sk->joints[right ? kOpRightShoulder : kOpLeftShoulder] = shoulder;
  sk->joints[right ? kRightShoulder : kLeftShoulder] = shoulder;
  sk->joints[right ? kOpRightElbow : kOpLeftElbow] = elbow;
  sk->joints[right ? kRightElbow : kLeftElbow] = elbow;
  sk->joints[right ? kOpRightWrist : kOpLeftWrist] = wrist;
  sk->joints[right ? kRightWrist : kLeftWrist] = wrist;
}

// The relaxed arm: hanging, a little forward of the trunk (leaning with it) and out, the
// elbow slightly bent.
Vec relaxed_palm_goal(const UpperBody& ub, double height, Hand hand) {
  const Vec shoulder = shoulder_of(ub, hand, height);
  const Vec dir =
      normalized((-1.0) * ub.up + 0.3 * ub.forward + (0.1 * side_sign(hand)) * ub.right);
  return shoulder + (0.95 * height * (kUpperArmLength + kElbowToPalm)) * dir;
}

void pose_leg(const Stance& st, const UpperBody& ub, double height, Hand side_hand, Skeleton* sk) {
  const double side = side_sign(side_hand);
  const bool right = side_hand == Hand::Right;
  const Vec hip = ub.pelvis + (side * kHipHalfWidth * height) * st.right;
  const Vec ankle_goal = st.at(side * kHipHalfWidth, kAnkleHeight, 0.0, height);
  Vec ankle;
  const Vec knee = solve_two_bone(hip, ankle_goal, kThighLength * height, kShinLength * height,
                                  st.forward, (-1.0) * st.up, &ankle);
  sk->frames[right ? kRightThigh : kLeftThigh] = frame_along(hip, knee - hip, st.right);
  sk->frames[right ? kRightShin : kLeftShin] = frame_along(knee, ankle - knee, st.right);
  sk->frames[right ? kRightFoot : kLeftFoot] = frame_from_axes(
      st.at(side * kHipHalfWidth, part_shape(kRightFoot).ay, kFootCentreForward, height), st.right,
      st.up);
  const Vec big_toe = st.at(side * (kHipHalfWidth - 0.015), 0.010, 0.105, height);
  const Vec small_toe = st.at(side * (kHipHalfWidth + 0.020), 0.010, 0.085, height);
  const Vec heel = st.at(side * kHipHalfWidth, 0.010, -0.030, height);
  using namespace spin;
  sk->joints[right ? kOpRightHip : kOpLeftHip] = hip;
  sk->joints[right ? kRightHip : kLeftHip] = hip;
  sk->joints[right ? kOpRightKnee : kOpLeftKnee] = knee;
  sk->joints[right ? kRightKnee : kLeftKnee] = knee;
  sk->joints[right ? kOpRightAnkle : kOpLeftAnkle] = ankle;
  sk->joints[right ? kRightAnkle : kLeftAnkle] = ankle;
  sk->joints[right ? kOpRightBigToe : kOpLeftBigToe] = big_toe;
  sk->joints[right ? kOpRightSmallToe : kOpLeftSmallToe] = small_toe;
  sk->joints[right ? kOpRightHeel : kOpLeftHeel] = heel;
}

Skeleton build_skeleton(const PersonPose& pose) {
  const double h = pose.height_cm;
  const Stance st = make_stance(pose.floor_position_cm, pose.yaw, pose.up);
  const std::optional<Vec> target =
      pose.palm_target_cm ? std::optional<Vec>(to_vec(*pose.palm_target_cm)) : std::nullopt;
  const Posture posture = target ? choose_posture(st, h, pose.hand, *target) : Posture{};
  const UpperBody ub = upper_body(st, h, posture);

  Skeleton sk;
  auto trunk_frame = [&](const double* c) {
    return frame_from_axes(ub.at(c[0], c[1], c[2], h), ub.right, ub.up);
  };
  sk.frames[kHeadPart] = trunk_frame(kHeadCentre);
  sk.frames[kNeckPart] = trunk_frame(kNeckBase);
  sk.frames[kChestPart] = trunk_frame(kChestCentre);
  sk.frames[kAbdomenPart] = trunk_frame(kAbdomenCentre);
  sk.frames[kPelvisPart] = trunk_frame(kPelvisCentre);

  // Trunk and face joints, in upper-body coordinates: (right, height above the floor when
  // standing, forward).
  using namespace spin;
  auto trunk = [&](std::uint32_t j, double r, double height_frac, double f) {
    sk.joints[j] = ub.at(r, height_frac - kHipHeight, f, h);
  };
  trunk(kOpMidHip, 0, kHipHeight, 0);
  trunk(kPelvis, 0, kHipHeight, 0);
  trunk(kSpine, 0, 0.640, -0.005);
  trunk(kThorax, 0, 0.815, 0.0);
  trunk(kOpNeck, 0, kShoulderHeight, 0.0);
  trunk(kNeck, 0, 0.865, 0.0);
  trunk(kJaw, 0, 0.885, 0.040);
  trunk(kHead, 0, 0.940, 0.010);
  trunk(kHeadTop, 0, 1.000, 0.010);
  trunk(kOpNose, 0, 0.935, 0.062);
  trunk(kNose, 0, 0.935, 0.062);
  trunk(kOpRightEye, 0.018, 0.948, 0.050);
  trunk(kRightEye, 0.018, 0.948, 0.050);
  trunk(kOpLeftEye, -0.018, 0.948, 0.050);
  trunk(kLeftEye, -0.018, 0.948, 0.050);
  trunk(kOpRightEar, 0.046, 0.935, 0.0);
  trunk(kRightEar, 0.046, 0.935, 0.0);
  trunk(kOpLeftEar, -0.046, 0.935, 0.0);
  trunk(kLeftEar, -0.046, 0.935, 0.0);

  for (Hand hand : {Hand::Left, Hand::Right}) {
    const bool reaching = target && hand == pose.hand;
    pose_arm(st, ub, h, hand, reaching ? *target : relaxed_palm_goal(ub, h, hand), &sk);
    pose_leg(st, ub, h, hand, &sk);
  }
  return sk;
}

// The shortest decimal text that reads back as the same double.
std::string shortest(double value) {
  char text[32];
  const auto result = std::to_chars(text, text + sizeof text, value);
  return std::string(text, result.ptr);
}

bool is_finite(const std::array<double, 3>& a) {
  return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]);
}

}  // namespace

Mannequin::Mannequin() {
  for (int part = 0; part < kPartCount; ++part) {
    const PartShape s = part_shape(part);
    const SimpleMesh sphere = make_uv_sphere(1.0f, s.segments, s.rings);
    const auto base = static_cast<std::uint32_t>(rest_.size());
    for (const auto& p : sphere.vertices) {
      const double x = p[0], y = p[1], z = p[2];
      if (!s.capsule) {
        rest_.push_back({s.ax * x, s.ay * y, s.az * z});
      } else if (y > 0) {
        rest_.push_back({s.ay * x, s.az + s.ay * y, s.ay * z});
      } else {
        rest_.push_back({s.ax * x, s.ax * y, s.ax * z});
      }
      part_of_.push_back(static_cast<std::uint32_t>(part));
    }
    for (const auto& t : sphere.triangles)
      triangles_.push_back({base + t[0], base + t[1], base + t[2]});
    // Vertex 0 of make_uv_sphere is its +y pole: on a hand, the centre of the palm.
    if (part == kLeftHand) left_palm_ = base;
    if (part == kRightHand) right_palm_ = base;
  }
}

BodyLayout Mannequin::layout(double height_cm) const {
  BodyLayout layout;
  layout.vertex_count = vertex_count();
  layout.joint_count = spin::kJointCount;
  layout.left_palm = left_palm_;
  layout.right_palm = right_palm_;
  layout.joints = BodyJoints{};  // the SPIN indices, which the mannequin follows
  layout.reference_height = kReferenceHeight;
  layout.height_cm = height_cm;
  layout.source = "hoifit mannequin";
  validate_body_layout(layout, layout.source);
  return layout;
}

std::string Mannequin::body_json(double height_cm) const {
  const BodyLayout l = layout(height_cm);
  std::string out = "{\n";
  out += "  \"vertex_count\": " + std::to_string(l.vertex_count) + ",\n";
  out += "  \"joint_count\": " + std::to_string(l.joint_count) + ",\n";
  out += "  \"palms\": {\"left\": " + std::to_string(l.left_palm) +
         ", \"right\": " + std::to_string(l.right_palm) + "},\n";
  out += "  \"joints\": {";
  for (std::size_t i = 0; i < kBodyJointFields.size(); ++i) {
    const BodyJointField& field = kBodyJointFields[i];
    out += (i ? ", \"" : "\"") + std::string(field.name) +
           "\": " + std::to_string(l.joints.*field.member);
  }
  out += "},\n";
  out += "  \"reference_height\": " + shortest(l.reference_height) + ",\n";
  out += "  \"height_cm\": " + shortest(l.height_cm) + "\n}\n";
  return out;
}

namespace {

void check_pose(const PersonPose& pose) {
  if (!std::isfinite(pose.height_cm) || pose.height_cm < 100.0 || pose.height_cm > 250.0)
    throw bad_input("mannequin: height " + std::to_string(pose.height_cm) +
                    " cm is outside [100, 250]");
  if (!is_finite(pose.up) || std::hypot(pose.up[0], pose.up[1], pose.up[2]) < 1e-6)
    throw bad_input("mannequin: the up direction must be a finite non-zero vector");
  {
    const Vec u = normalized(to_vec(pose.up));
    if (u.y > -0.5)
      throw bad_input("mannequin: the up direction is more than 60 degrees from camera -y");
  }
  if (!is_finite(pose.floor_position_cm) || !std::isfinite(pose.yaw) ||
      (pose.palm_target_cm && !is_finite(*pose.palm_target_cm)))
    throw bad_input("mannequin: a pose parameter is not finite");
}

// A rest-shape vertex q of a part posed by its bone frame.
std::array<float, 3> posed_vertex(const BoneFrame& f, const std::array<double, 3>& q,
                                  double height) {
  return to_float(f.origin + height * (q[0] * f.ex + q[1] * f.ey + q[2] * f.ez));
}

std::vector<std::array<float, 3>> posed_joints(const Skeleton& sk) {
  std::vector<std::array<float, 3>> joints;
  joints.reserve(spin::kJointCount);
  for (const Vec& j : sk.joints) joints.push_back(to_float(j));
  return joints;
}

}  // namespace

PersonFrame Mannequin::pose(const PersonPose& pose) const {
  check_pose(pose);
  const Skeleton sk = build_skeleton(pose);
  PersonFrame frame;
  frame.vertices.reserve(rest_.size());
  for (std::size_t i = 0; i < rest_.size(); ++i)
    frame.vertices.push_back(posed_vertex(sk.frames[part_of_[i]], rest_[i], pose.height_cm));
  frame.joints = posed_joints(sk);
  return frame;
}

PersonSkeleton Mannequin::pose_skeleton(const PersonPose& pose) const {
  check_pose(pose);
  const Skeleton sk = build_skeleton(pose);
  PersonSkeleton out;
  out.joints = posed_joints(sk);
  for (const Hand hand : {Hand::Left, Hand::Right}) {
    const std::uint32_t v = palm_vertex(hand);
    out.palms[hand == Hand::Left ? 0 : 1] =
        posed_vertex(sk.frames[part_of_[v]], rest_[v], pose.height_cm);
  }
  return out;
}

double Mannequin::upper_arm_length(double height_cm) { return kUpperArmLength * height_cm; }
double Mannequin::forearm_length(double height_cm) { return kForearmLength * height_cm; }
double Mannequin::thigh_length(double height_cm) { return kThighLength * height_cm; }
double Mannequin::shin_length(double height_cm) { return kShinLength * height_cm; }
double Mannequin::arm_reach(double height_cm) {
  return (kUpperArmLength + kElbowToPalm) * height_cm;
}

std::array<double, 3> Mannequin::stance_for_reach(const std::array<double, 3>& target,
                                                  double floor_y, double yaw, Hand hand,
                                                  double height_cm) {
  const Stance st = make_stance({target[0], floor_y, target[2]}, yaw);
  const double reach = arm_reach(height_cm);
  const double rise = (floor_y - target[1]) - kShoulderHeight * height_cm;  // target above shoulder
  const double wanted = 0.85 * reach;
  const double ahead =
      std::max(0.35 * reach, std::sqrt(std::max(0.0, wanted * wanted - rise * rise)));
  const Vec floor =
      st.floor - ahead * st.forward - (side_sign(hand) * kShoulderHalfWidth * height_cm) * st.right;
  return {floor.x, floor_y, floor.z};
}

double Mannequin::yaw_towards(const std::array<double, 3>& from, const std::array<double, 3>& to) {
  return std::atan2(to[0] - from[0], to[2] - from[2]);
}

PersonFrame to_reference_units(const PersonFrame& frame, double height_cm) {
  if (frame.joints.size() != spin::kJointCount)
    throw internal_error("to_reference_units: expected 49 joints, got " +
                         std::to_string(frame.joints.size()));
  if (!std::isfinite(height_cm) || height_cm <= 0.0)
    throw internal_error("to_reference_units: height must be positive");
  const auto root = frame.joints[spin::kPelvis];
  const double scale = Mannequin::kReferenceHeight / height_cm;
  auto convert = [&](const std::array<float, 3>& p) {
    return std::array<float, 3>{static_cast<float>((double(p[0]) - root[0]) * scale),
                                static_cast<float>((double(p[1]) - root[1]) * scale),
                                static_cast<float>((double(p[2]) - root[2]) * scale)};
  };
  PersonFrame out;
  out.vertices.reserve(frame.vertices.size());
  for (const auto& v : frame.vertices) out.vertices.push_back(convert(v));
  out.joints.reserve(frame.joints.size());
  for (const auto& j : frame.joints) out.joints.push_back(convert(j));
  return out;
}

}  // namespace hoifit
