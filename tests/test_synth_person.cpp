// The procedural person: its layout, the body directions computed from its joints exactly
// as REFERENCE.md §2 says, the palm on reachable targets, limb lengths under IK, the
// reference-unit export and determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include "hoifit/body.hpp"
#include "hoifit/error.hpp"
#include "hoifit/human.hpp"
#include "hoifit/synth_person.hpp"

using hoifit::Hand;
using hoifit::Mannequin;
using hoifit::PersonFrame;
using hoifit::PersonPose;
using hoifit::PersonSkeleton;
namespace spin = hoifit::spin;

namespace {

using V = std::array<double, 3>;
V sub(const std::array<float, 3>& a, const std::array<float, 3>& b) {
  return {double(a[0]) - b[0], double(a[1]) - b[1], double(a[2]) - b[2]};
}
V sub(const V& a, const std::array<float, 3>& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V cross(const V& a, const V& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const V& a, const V& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const V& a) { return std::sqrt(dot(a, a)); }
double angle_deg(const V& a, const V& b) {
  return std::acos(std::clamp(dot(a, b) / (norm(a) * norm(b)), -1.0, 1.0)) * 180.0 /
         std::numbers::pi;
}
double dist(const std::array<float, 3>& a, const std::array<float, 3>& b) {
  return norm(sub(a, b));
}

// REFERENCE.md §2: facing normal = (j33 - j28) x (j34 - j27), flipped to agree with the arm
// j31 - j33.
V facing_normal(const PersonFrame& f) {
  const auto& j = f.joints;
  V n = cross(sub(j[33], j[28]), sub(j[34], j[27]));
  if (dot(n, sub(j[31], j[33])) < 0) n = {-n[0], -n[1], -n[2]};
  return n;
}
// Ground normal = (j22 - j30) x (j19 - j25), flipped to agree with the leg j29 - j30.
V ground_normal(const PersonFrame& f) {
  const auto& j = f.joints;
  V n = cross(sub(j[22], j[30]), sub(j[19], j[25]));
  if (dot(n, sub(j[29], j[30])) < 0) n = {-n[0], -n[1], -n[2]};
  return n;
}

// A person standing so as to reach `target` (floor at camera y = floor_y) and facing `yaw`.
PersonPose reaching_pose(const V& target, double floor_y, double yaw, Hand hand, double height) {
  PersonPose p;
  p.height_cm = height;
  p.yaw = yaw;
  p.hand = hand;
  p.floor_position_cm = Mannequin::stance_for_reach(target, floor_y, yaw, hand, height);
  p.palm_target_cm = target;
  return p;
}

const Mannequin& mannequin() {
  static const Mannequin m;
  return m;
}

}  // namespace

TEST(SynthPerson, LayoutValidatesAndDescribesTheMesh) {
  const Mannequin& m = mannequin();
  const hoifit::BodyLayout layout = m.layout(168.0);
  EXPECT_NO_THROW(hoifit::validate_body_layout(layout, "mannequin"));
  EXPECT_EQ(layout.vertex_count, m.vertex_count());
  EXPECT_GE(m.vertex_count(), 2000u);
  EXPECT_LE(m.vertex_count(), 6000u);
  EXPECT_EQ(layout.joint_count, 49u);
  EXPECT_EQ(layout.left_palm, m.palm_vertex(Hand::Left));
  EXPECT_EQ(layout.right_palm, m.palm_vertex(Hand::Right));
  EXPECT_NE(layout.left_palm, layout.right_palm);
  EXPECT_EQ(layout.joints.right_shoulder, spin::kRightShoulder);
  EXPECT_EQ(layout.joints.left_knee, spin::kLeftKnee);
  EXPECT_DOUBLE_EQ(layout.reference_height, Mannequin::kReferenceHeight);
  EXPECT_DOUBLE_EQ(layout.height_cm, 168.0);
  for (const auto& t : m.triangles())
    for (auto i : t) ASSERT_LT(i, m.vertex_count());
  EXPECT_GT(m.triangles().size(), m.vertex_count());
}

TEST(SynthPerson, StandingBodySpansItsHeightOnTheFloor) {
  for (double height : {155.0, 175.0, 190.0}) {
    PersonPose p;
    p.height_cm = height;
    p.floor_position_cm = {10, 80, 300};
    p.yaw = 0.7;
    const PersonFrame f = mannequin().pose(p);
    ASSERT_EQ(f.vertices.size(), mannequin().vertex_count());
    ASSERT_EQ(f.joints.size(), 49u);
    double top = 1e9, bottom = -1e9;
    for (const auto& v : f.vertices) {
      top = std::min(top, double(v[1]));
      bottom = std::max(bottom, double(v[1]));
    }
    EXPECT_NEAR(bottom, 80.0, 1e-3);
    EXPECT_NEAR(bottom - top, height, 1e-3);
    // Anatomical order from the top down (camera y grows downwards).
    const auto& j = f.joints;
    EXPECT_LT(j[spin::kHeadTop][1], j[spin::kNose][1]);
    EXPECT_LT(j[spin::kNose][1], j[spin::kNeck][1]);
    EXPECT_LT(j[spin::kNeck][1], j[spin::kRightShoulder][1]);
    EXPECT_LT(j[spin::kRightShoulder][1], j[spin::kRightElbow][1]);
    EXPECT_LT(j[spin::kRightHip][1], j[spin::kRightKnee][1]);
    EXPECT_LT(j[spin::kRightKnee][1], j[spin::kRightAnkle][1]);
    EXPECT_LT(j[spin::kRightAnkle][1], j[spin::kOpRightBigToe][1]);
    // Pelvis is the mean of the hips; OpenPose and LSP copies agree.
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(j[spin::kPelvis][k], 0.5 * (j[spin::kLeftHip][k] + j[spin::kRightHip][k]), 1e-3);
      EXPECT_FLOAT_EQ(j[spin::kOpRightWrist][k], j[spin::kRightWrist][k]);
      EXPECT_FLOAT_EQ(j[spin::kOpLeftHip][k], j[spin::kLeftHip][k]);
    }
  }
}

TEST(SynthPerson, FacingNormalPointsTowardsTheObject) {
  const double floor_y = 90.0;
  for (double yaw : {-2.5, -1.0, 0.0, 0.6, 2.0, 3.0}) {
    for (Hand hand : {Hand::Left, Hand::Right}) {
      for (double target_height : {45.0, 95.0, 120.0}) {
        const V forward = {std::sin(yaw), 0.0, std::cos(yaw)};
        const V target = {20.0 + 50 * forward[0], floor_y - target_height, 250.0 + 50 * forward[2]};
        const PersonFrame f = mannequin().pose(reaching_pose(target, floor_y, yaw, hand, 175.0));
        // The object's centre lies 35 cm beyond the handle, in the direction the person
        // faces; the angle is seen from the pelvis.
        const V object = {target[0] + 35 * forward[0], target[1], target[2] + 35 * forward[2]};
        const V to_object = sub(object, f.joints[spin::kPelvis]);
        EXPECT_LT(angle_deg(facing_normal(f), to_object), 30.0)
            << "yaw " << yaw << " hand " << int(hand) << " height " << target_height;
      }
    }
  }
  // Relaxed arms only: the normal is the direction faced.
  PersonPose p;
  p.yaw = 1.2;
  EXPECT_LT(angle_deg(facing_normal(mannequin().pose(p)), {std::sin(1.2), 0.0, std::cos(1.2)}),
            1.0);
}

TEST(SynthPerson, GroundNormalPointsUp) {
  for (double yaw : {-2.0, 0.0, 1.0}) {
    for (double target_height : {40.0, 100.0}) {
      const V target = {0.0, 100.0 - target_height, 200.0};
      const PersonFrame f = mannequin().pose(reaching_pose(target, 100.0, yaw, Hand::Right, 160.0));
      EXPECT_LT(angle_deg(ground_normal(f), {0.0, -1.0, 0.0}), 20.0) << "yaw " << yaw;
    }
  }
}

TEST(SynthPerson, PalmLandsOnReachableTargets) {
  const double floor_y = 70.0;
  int checked = 0;
  for (double height : {155.0, 175.0, 190.0}) {
    for (Hand hand : {Hand::Left, Hand::Right}) {
      for (double yaw : {-1.5, 0.3, 2.8}) {
        for (double target_height : {40.0, 70.0, 100.0, 130.0, 160.0}) {
          const V target = {-30.0, floor_y - target_height, 220.0};
          const PersonPose p = reaching_pose(target, floor_y, yaw, hand, height);
          const PersonFrame f = mannequin().pose(p);
          const auto& palm = f.vertices[mannequin().palm_vertex(hand)];
          EXPECT_LT(norm(sub(target, palm)), 1.0)
              << "height " << height << " yaw " << yaw << " target height " << target_height;
          ++checked;
        }
      }
    }
  }
  EXPECT_EQ(checked, 90);
  // Small moves of the target (a handle on an opening door) keep the palm on it, with the
  // feet where they were.
  const V start = {0.0, -10.0, 200.0};
  PersonPose p = reaching_pose(start, floor_y, 0.0, Hand::Right, 175.0);
  const PersonFrame first = mannequin().pose(p);
  for (int k = 1; k <= 10; ++k) {
    const V target = {start[0] + 2.0 * k, start[1], start[2] - 1.5 * k};
    p.palm_target_cm = target;
    const PersonFrame f = mannequin().pose(p);
    EXPECT_LT(norm(sub(target, f.vertices[mannequin().palm_vertex(Hand::Right)])), 1.0);
    EXPECT_LT(dist(f.joints[spin::kLeftAnkle], first.joints[spin::kLeftAnkle]), 1e-3);
  }
}

TEST(SynthPerson, OutOfReachTargetIsPointedAt) {
  PersonPose p;
  p.floor_position_cm = {0, 90, 300};
  p.palm_target_cm = V{0, -200, 600};
  const PersonFrame f = mannequin().pose(p);
  const auto& shoulder = f.joints[spin::kRightShoulder];
  const auto& palm = f.vertices[mannequin().palm_vertex(Hand::Right)];
  EXPECT_NEAR(dist(palm, shoulder), Mannequin::arm_reach(175.0), 1e-2);
  EXPECT_LT(angle_deg(sub(*p.palm_target_cm, shoulder), sub(palm, shoulder)), 1.0);
}

TEST(SynthPerson, LimbsKeepTheirLengthsUnderIk) {
  for (double height : {155.0, 190.0}) {
    for (double target_height : {35.0, 90.0, 150.0}) {
      for (Hand hand : {Hand::Left, Hand::Right}) {
        const V target = {10.0, 80.0 - target_height, 260.0};
        const PersonFrame f = mannequin().pose(reaching_pose(target, 80.0, -0.4, hand, height));
        const auto& j = f.joints;
        const double tol = 1e-3 * height;
        EXPECT_NEAR(dist(j[spin::kRightShoulder], j[spin::kRightElbow]),
                    Mannequin::upper_arm_length(height), tol);
        EXPECT_NEAR(dist(j[spin::kLeftShoulder], j[spin::kLeftElbow]),
                    Mannequin::upper_arm_length(height), tol);
        EXPECT_NEAR(dist(j[spin::kRightElbow], j[spin::kRightWrist]),
                    Mannequin::forearm_length(height), tol);
        EXPECT_NEAR(dist(j[spin::kLeftElbow], j[spin::kLeftWrist]),
                    Mannequin::forearm_length(height), tol);
        EXPECT_NEAR(dist(j[spin::kRightHip], j[spin::kRightKnee]), Mannequin::thigh_length(height),
                    tol);
        EXPECT_NEAR(dist(j[spin::kLeftHip], j[spin::kLeftKnee]), Mannequin::thigh_length(height),
                    tol);
        EXPECT_NEAR(dist(j[spin::kRightKnee], j[spin::kRightAnkle]), Mannequin::shin_length(height),
                    tol);
        EXPECT_NEAR(dist(j[spin::kLeftKnee], j[spin::kLeftAnkle]), Mannequin::shin_length(height),
                    tol);
        EXPECT_NEAR(dist(j[spin::kLeftShoulder], j[spin::kRightShoulder]), 0.23 * height, tol);
        // Knees bend forwards, never backwards.
        const V forward = {std::sin(-0.4), 0.0, std::cos(-0.4)};
        EXPECT_GE(dot(sub(j[spin::kRightKnee], j[spin::kRightAnkle]), forward), -tol);
      }
    }
  }
}

TEST(SynthPerson, ReferenceUnitsAreRootCentredAndScaled) {
  PersonPose p;
  p.height_cm = 162.0;
  p.floor_position_cm = {-40, 95, 280};
  p.yaw = 2.2;
  const PersonFrame cm = mannequin().pose(p);
  const PersonFrame ref = hoifit::to_reference_units(cm, p.height_cm);
  ASSERT_EQ(ref.vertices.size(), cm.vertices.size());
  ASSERT_EQ(ref.joints.size(), 49u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(ref.joints[spin::kPelvis][k], 0.0, 1e-6);
    EXPECT_NEAR(0.5 * (ref.joints[spin::kLeftHip][k] + ref.joints[spin::kRightHip][k]), 0.0, 1e-5);
  }
  double top = 1e9, bottom = -1e9;
  for (const auto& v : ref.vertices) {
    top = std::min(top, double(v[1]));
    bottom = std::max(bottom, double(v[1]));
  }
  EXPECT_NEAR(bottom - top, Mannequin::kReferenceHeight, 1e-4);
  // Camera-aligned: differences are the camera-frame differences, scaled.
  const double s = Mannequin::kReferenceHeight / p.height_cm;
  const auto a = sub(ref.vertices[100], ref.vertices[2000]);
  const auto b = sub(cm.vertices[100], cm.vertices[2000]);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(a[k], s * b[k], 1e-5);
}

TEST(SynthPerson, PosingIsDeterministic) {
  const V target = {5.0, 10.0, 240.0};
  const PersonPose p = reaching_pose(target, 90.0, 0.4, Hand::Left, 181.0);
  const PersonFrame a = mannequin().pose(p);
  const PersonFrame b = Mannequin().pose(p);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.joints, b.joints);
  EXPECT_EQ(mannequin().triangles(), Mannequin().triangles());
}

TEST(SynthPerson, RejectsBadParameters) {
  PersonPose p;
  p.height_cm = 50.0;
  EXPECT_THROW(mannequin().pose(p), hoifit::Error);
  p.height_cm = 175.0;
  p.yaw = std::nan("");
  EXPECT_THROW(mannequin().pose(p), hoifit::Error);
}

TEST(SynthPerson, FacingNormalIsTheHeadingWhenStandingUpright) {
  // Targets the standing person reaches without crouching: the trunk stays upright and the
  // normal is the horizontal heading, whichever hand reaches (the flip reads the right arm,
  // which hangs slightly forwards when relaxed).
  for (double yaw : {-2.0, 0.5, 3.0}) {
    for (Hand hand : {Hand::Left, Hand::Right}) {
      const V forward = {std::sin(yaw), 0.0, std::cos(yaw)};
      const V target = {30 * forward[0], -30.0, 250.0 + 30 * forward[2]};
      const PersonFrame f = mannequin().pose(reaching_pose(target, 90.0, yaw, hand, 175.0));
      EXPECT_LT(angle_deg(facing_normal(f), forward), 1.0) << "yaw " << yaw;
    }
  }
}

TEST(SynthPerson, LowTargetsBendTheKneesWithTheTrunkWithin25Degrees) {
  // A handle 20-60 cm above the floor, 25-40 cm ahead of the feet: the palm lands on it, the
  // pelvis goes down, and the facing normal stays within 25 degrees of the heading.
  const double floor_y = 80.0;
  for (double yaw : {-1.0, 0.4}) {
    for (Hand hand : {Hand::Left, Hand::Right}) {
      for (double target_height : {20.0, 35.0, 60.0}) {
        for (double ahead : {25.0, 40.0}) {
          const V forward = {std::sin(yaw), 0.0, std::cos(yaw)};
          const V right = {std::cos(yaw), 0.0, -std::sin(yaw)};
          const double side = hand == Hand::Right ? 1.0 : -1.0;
          PersonPose p;
          p.yaw = yaw;
          p.hand = hand;
          p.floor_position_cm = {0.0, floor_y, 200.0};
          p.palm_target_cm = V{ahead * forward[0] + side * 20.0 * right[0], floor_y - target_height,
                               200.0 + ahead * forward[2] + side * 20.0 * right[2]};
          const PersonFrame f = mannequin().pose(p);
          const std::string where = "yaw " + std::to_string(yaw) + " height " +
                                    std::to_string(target_height) + " ahead " +
                                    std::to_string(ahead);
          EXPECT_LT(norm(sub(*p.palm_target_cm, f.vertices[mannequin().palm_vertex(hand)])), 1.0)
              << where;
          EXPECT_LT(angle_deg(facing_normal(f), forward), 25.01) << where;
          EXPECT_GT(f.joints[spin::kPelvis][1], floor_y - 0.53 * 175.0 + 5.0) << where;  // crouched
        }
      }
    }
  }
}

TEST(SynthPerson, SkeletonIsThePosesJointsAndPalms) {
  PersonPose p = reaching_pose({10.0, 40.0, 260.0}, 90.0, 0.7, Hand::Left, 168.0);
  for (int k = 0; k < 2; ++k) {
    const PersonFrame f = mannequin().pose(p);
    const PersonSkeleton s = mannequin().pose_skeleton(p);
    EXPECT_EQ(s.joints, f.joints);
    EXPECT_EQ(s.palms[0], f.vertices[mannequin().palm_vertex(Hand::Left)]);
    EXPECT_EQ(s.palms[1], f.vertices[mannequin().palm_vertex(Hand::Right)]);
    p.palm_target_cm.reset();
  }
}

TEST(SynthPerson, BodyJsonRoundTrips) {
  const Mannequin& m = mannequin();
  const hoifit::BodyLayout parsed = hoifit::parse_body_json(m.body_json(171.5), "body.json");
  const hoifit::BodyLayout expected = m.layout(171.5);
  EXPECT_EQ(parsed.vertex_count, expected.vertex_count);
  EXPECT_EQ(parsed.joint_count, expected.joint_count);
  EXPECT_EQ(parsed.left_palm, expected.left_palm);
  EXPECT_EQ(parsed.right_palm, expected.right_palm);
  for (const auto& field : hoifit::kBodyJointFields)
    EXPECT_EQ(parsed.joints.*field.member, expected.joints.*field.member) << field.name;
  EXPECT_DOUBLE_EQ(parsed.reference_height, expected.reference_height);
  EXPECT_DOUBLE_EQ(parsed.height_cm, 171.5);
}

TEST(SynthPerson, StandsOnATiltedFloor) {
  // A camera pitched down by 20 degrees sees the floor's up direction tilted.
  const double pitch = 20.0 * std::numbers::pi / 180.0;
  PersonPose p;
  p.up = {0.0, -std::cos(pitch), std::sin(pitch)};
  p.floor_position_cm = {0, 120, 300};
  p.yaw = 0.8;
  p.hand = Hand::Left;
  p.palm_target_cm = V{-20.0, 20.0, 330.0};
  const PersonFrame f = mannequin().pose(p);
  EXPECT_LT(angle_deg(ground_normal(f), p.up), 20.0);
  // The reference's normal leans back (its ankles are above the floor, ~15 degrees); hoifit's
  // from the toes and heels (GroundMode::Heels) is the floor's.
  EXPECT_GT(angle_deg(ground_normal(f), p.up), 10.0);
  const auto heels = hoifit::body_ground_normal(f.joints, mannequin().layout(175).joints,
                                                hoifit::GroundMode::Heels);
  ASSERT_TRUE(heels);
  EXPECT_LT(angle_deg({(*heels)[0], (*heels)[1], (*heels)[2]}, p.up), 0.5);
  EXPECT_LT(angle_deg(sub(f.joints[spin::kNeck], f.joints[spin::kPelvis]), p.up), 1.0);  // upright
  EXPECT_LT(norm(sub(*p.palm_target_cm, f.vertices[mannequin().palm_vertex(Hand::Left)])), 1.0);
  p.up = {1.0, 0.0, 0.0};
  EXPECT_THROW(mannequin().pose(p), hoifit::Error);
}
