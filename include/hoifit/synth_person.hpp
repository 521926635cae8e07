// hoifit: a procedural person for the synthetic benchmark (issue 4 §2).
//
// No SMPL assets can be shipped, so the synthetic videos use a mannequin: 17 closed
// ellipsoids and capsules (head, neck, chest, abdomen, pelvis, upper arms, forearms, hands,
// thighs, shins, feet), each rigidly attached to one bone of a skeleton, about 3800
// vertices in all. The body parts overlap; the mesh is a union of closed components, not a
// single manifold.
//
// Conventions (REFERENCE.md §2):
//   - Everything is posed in the camera frame, OpenCV style (x right, y down, z forward), in
//     cm. The floor is level in that frame ("up" is camera -y) unless PersonPose::up says
//     otherwise (a pitched or rolled camera).
//   - The person stands with the floor point midway between the ankles at
//     PersonPose::floor_position_cm and faces the horizontal direction (sin yaw, 0, cos yaw):
//     yaw 0 faces +z (away from the camera, back to it), yaw pi faces the camera. The
//     person's right is then (cos yaw, 0, -sin yaw).
//   - Proportions are fixed fractions of the height (after anthropometric tables); the
//     standing mesh spans exactly height_cm from the soles to the top of the head.
//   - The 49 joints follow SPIN's order (25 OpenPose BODY_25 joints, then the 24 of the
//     SMPL regressors: LSP, MPII, H36M and the face points); the constants in
//     hoifit::spin name them. Joints that two conventions share (e.g. OpenPose and LSP right
//     hip, 9 and 27) are placed at the same point.
//   - The root is the pelvis joint (SPIN 39, equal to OpenPose MidHip 8): the midpoint of the
//     two hip joints.
//   - Reference units (the EFT convention of the smplmesh/*.obj files): the posed body minus
//     the root, divided by height_cm / kReferenceHeight, with the camera frame's axes (no
//     rotation, no translation). The standing mannequin is kReferenceHeight = 1.709 units
//     tall, like the reference SMPL mesh, so the SMPL default layout scales it right too.
//
// Posing: the chosen hand reaches so that its palm vertex lands on palm_target_cm, by
// analytic two-bone IK (shoulder-elbow, elbow-palm; elbow bending outwards, down and back);
// the other arm hangs relaxed, slightly forward of the body. When the target is too low or
// too far for the standing shoulder, the person crouches (the pelvis lowers and moves back,
// the knees bend by two-bone IK, the feet stay planted) and leans forward about the hips:
// the posture of least effort (crouch / 0.38 of the height + half the lean / 25 degrees,
// so bending forward comes before squatting) that brings the target within 98% of the
// arm's reach. The crouch goes down to 0.38 of the height (a deep squat), the lean to 25
// degrees only: the trunk's normal is the facing normal of REFERENCE.md §2, which so stays
// within 30 degrees of the heading, and low targets are reached by bending the knees.
// A target that is still out of reach is pointed at with the arm straight. Without a target
// both arms hang relaxed. Posing is a pure function of PersonPose (deterministic).
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hoifit/body.hpp"

namespace hoifit {

// SPIN's 49-joint order.
namespace spin {
inline constexpr std::uint32_t kJointCount = 49;
// OpenPose BODY_25
inline constexpr std::uint32_t kOpNose = 0, kOpNeck = 1, kOpRightShoulder = 2,
                               kOpRightElbow = 3, kOpRightWrist = 4, kOpLeftShoulder = 5,
                               kOpLeftElbow = 6, kOpLeftWrist = 7, kOpMidHip = 8,
                               kOpRightHip = 9, kOpRightKnee = 10, kOpRightAnkle = 11,
                               kOpLeftHip = 12, kOpLeftKnee = 13, kOpLeftAnkle = 14,
                               kOpRightEye = 15, kOpLeftEye = 16, kOpRightEar = 17,
                               kOpLeftEar = 18, kOpLeftBigToe = 19, kOpLeftSmallToe = 20,
                               kOpLeftHeel = 21, kOpRightBigToe = 22, kOpRightSmallToe = 23,
                               kOpRightHeel = 24;
// LSP, MPII, H36M and face joints
inline constexpr std::uint32_t kRightAnkle = 25, kRightKnee = 26, kRightHip = 27,
                               kLeftHip = 28, kLeftKnee = 29, kLeftAnkle = 30,
                               kRightWrist = 31, kRightElbow = 32, kRightShoulder = 33,
                               kLeftShoulder = 34, kLeftElbow = 35, kLeftWrist = 36,
                               kNeck = 37, kHeadTop = 38, kPelvis = 39, kThorax = 40,
                               kSpine = 41, kJaw = 42, kHead = 43, kNose = 44, kLeftEye = 45,
                               kRightEye = 46, kLeftEar = 47, kRightEar = 48;
}  // namespace spin

struct PersonPose {
  double height_cm = 175.0;                          // 100 to 250
  std::array<double, 3> floor_position_cm{0, 0, 0};  // floor point midway between the ankles
  double yaw = 0.0;                                  // radians, see the conventions above
  Hand hand = Hand::Right;                           // the hand that reaches
  std::optional<std::array<double, 3>> palm_target_cm;  // none: both arms relaxed
  // The floor's upward normal in the camera frame (any length); the heading
  // (sin yaw, 0, cos yaw) is made perpendicular to it. Within 60 degrees of camera -y.
  std::array<double, 3> up{0, -1, 0};
};

struct PersonFrame {
  std::vector<std::array<float, 3>> vertices;  // Mannequin::vertex_count()
  std::vector<std::array<float, 3>> joints;    // spin::kJointCount, SPIN order
};

// The joints and palm vertices of a pose without the rest of the mesh (for planning).
struct PersonSkeleton {
  std::vector<std::array<float, 3>> joints;   // spin::kJointCount, SPIN order
  std::array<std::array<float, 3>, 2> palms;  // [Hand]: the palm vertices
};

class Mannequin {
 public:
  // Height of the standing mannequin in reference units (BodyLayout::reference_height).
  static constexpr double kReferenceHeight = 1.709;

  Mannequin();

  std::uint32_t vertex_count() const { return static_cast<std::uint32_t>(rest_.size()); }
  // The mesh topology, the same for every pose (0-based, wound like make_uv_sphere).
  const std::vector<std::array<std::uint32_t, 3>>& triangles() const { return triangles_; }
  // The vertex at the centre of each palm, on the palm's surface.
  std::uint32_t palm_vertex(Hand hand) const {
    return hand == Hand::Left ? left_palm_ : right_palm_;
  }

  // The BodyLayout that describes this mannequin for body.json: its vertex count, 49
  // joints with the SPIN indices, its palms, kReferenceHeight and the given height.
  BodyLayout layout(double height_cm) const;
  // That layout as body.json text (every key written; parse_body_json reads it back).
  std::string body_json(double height_cm) const;

  // Poses the body in the camera frame, in cm. Throws Error (BadInput) for a height outside
  // [100, 250] or a non-finite number.
  PersonFrame pose(const PersonPose& pose) const;
  // The same pose's joints and palm vertices (equal to pose()'s), without the mesh.
  PersonSkeleton pose_skeleton(const PersonPose& pose) const;

  // Limb lengths in cm for a person of the given height (kept exactly by the IK).
  static double upper_arm_length(double height_cm);
  static double forearm_length(double height_cm);  // elbow to wrist
  static double thigh_length(double height_cm);
  static double shin_length(double height_cm);
  // Distance from the shoulder to the palm vertex with the arm straight.
  static double arm_reach(double height_cm);

  // For a level floor (up = camera -y): a floor position (at camera height floor_y) from
  // which a person of the given height facing `yaw` reaches `target` with `hand`
  // comfortably: the target straight ahead of the reaching shoulder, at about 85% of the
  // arm's reach when the height allows (crouching does the rest for low targets).
  static std::array<double, 3> stance_for_reach(const std::array<double, 3>& target,
                                                double floor_y, double yaw, Hand hand,
                                                double height_cm);
  // The yaw that faces from `from` toward `to` (horizontally).
  static double yaw_towards(const std::array<double, 3>& from, const std::array<double, 3>& to);

 private:
  std::vector<std::array<double, 3>> rest_;  // each part's local shape, height 1
  std::vector<std::uint32_t> part_of_;       // part index of each vertex
  std::vector<std::array<std::uint32_t, 3>> triangles_;
  std::uint32_t left_palm_ = 0;
  std::uint32_t right_palm_ = 0;
};

// The frame in reference units (see above): vertices and joints minus the pelvis joint,
// divided by height_cm / Mannequin::kReferenceHeight.
PersonFrame to_reference_units(const PersonFrame& frame, double height_cm);

}  // namespace hoifit
