// hoifit: the human body layout, i.e. which vertices and joints of the per-frame body
// estimates (smplv2d, smplmesh, joints3d) the method reads, and how tall the body is.
//
// The defaults are SMPL's (6890 vertices) with SPIN's 49 joints, as the D3D-HOI reference
// uses them (REFERENCE.md §2). A video folder may hold a `body.json` that overrides any of
// them, so that other bodies (e.g. hoifit's synthetic mannequin) work too:
//
//   {
//     "vertex_count": 6890,        vertices per frame in smplv2d (V x 2) and smplmesh (V)
//     "joint_count": 49,           joints per frame in joints3d (J x 3)
//     "palms": {"left": 2005, "right": 5466},
//                                  vertices where the hands touch the object
//     "joints": {"right_shoulder": 33, ...},
//                                  any subset of the ten names of BodyJoints below
//     "reference_height": 1.709,   the standing body's height in mesh units
//     "height_cm": 175             the real height that stands for (the mesh is scaled
//                                  by height_cm / reference_height)
//   }
//
// Every key is optional and keeps the SMPL default when absent; an unknown key, a value of
// the wrong type, an index outside [0, vertex_count) or [0, joint_count), or a height that
// is not a positive finite number is Error (BadInput): "<file>: <problem>".
#pragma once
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace hoifit {

// The hand that touches the object (its palm vertex: BodyLayout::left_palm / right_palm).
enum class Hand { Left, Right };

// Joint indices the body directions are computed from (REFERENCE.md §2; the numbers are
// SPIN's 49-joint order):
//   facing normal = (right_shoulder - left_hip) x (left_shoulder - right_hip), flipped to
//                   agree with the arm right_wrist - right_shoulder;
//   ground normal = (right_big_toe - left_ankle) x (left_big_toe - right_ankle), flipped to
//                   agree with the leg left_knee - left_ankle;
//   hoifit's ground normal (GroundMode::Heels, human.hpp) = (right_big_toe - left_heel) x
//                   (left_big_toe - right_heel), the same flip: toes and heels lie on the
//                   floor, ankles ~8 cm above it.
struct BodyJoints {
  std::uint32_t right_shoulder = 33;
  std::uint32_t left_hip = 28;
  std::uint32_t left_shoulder = 34;
  std::uint32_t right_hip = 27;
  std::uint32_t right_wrist = 31;
  std::uint32_t right_big_toe = 22;
  std::uint32_t left_ankle = 30;
  std::uint32_t left_big_toe = 19;
  std::uint32_t right_ankle = 25;
  std::uint32_t left_knee = 29;
  std::uint32_t left_heel = 21;
  std::uint32_t right_heel = 24;
};

// The body.json name of each BodyJoints member (for parsing, validating and printing).
struct BodyJointField {
  std::string_view name;
  std::uint32_t BodyJoints::*member;
};
inline constexpr std::array<BodyJointField, 12> kBodyJointFields = {{
    {"right_shoulder", &BodyJoints::right_shoulder},
    {"left_hip", &BodyJoints::left_hip},
    {"left_shoulder", &BodyJoints::left_shoulder},
    {"right_hip", &BodyJoints::right_hip},
    {"right_wrist", &BodyJoints::right_wrist},
    {"right_big_toe", &BodyJoints::right_big_toe},
    {"left_ankle", &BodyJoints::left_ankle},
    {"left_big_toe", &BodyJoints::left_big_toe},
    {"right_ankle", &BodyJoints::right_ankle},
    {"left_knee", &BodyJoints::left_knee},
    {"left_heel", &BodyJoints::left_heel},
    {"right_heel", &BodyJoints::right_heel},
}};

struct BodyLayout {
  std::uint32_t vertex_count = 6890;
  std::uint32_t joint_count = 49;
  std::uint32_t left_palm = 2005;   // vertex index
  std::uint32_t right_palm = 5466;  // vertex index
  BodyJoints joints;
  double reference_height = 1.709;  // mesh units
  double height_cm = 175.0;
  std::string source = "SMPL defaults";  // or the path of the body.json it came from

  // Mesh units to cm: height_cm / reference_height.
  double scale_to_cm() const { return height_cm / reference_height; }
};

// Throws Error (BadInput) "<name>: <problem>" unless every index is within its count, the
// counts are positive and both heights are positive and finite.
void validate_body_layout(const BodyLayout& layout, std::string_view name);

// Parses body.json text (schema above) into the SMPL defaults overridden by its keys, and
// validates the result; `name` is used in error messages and as `source`.
BodyLayout parse_body_json(std::string_view text, std::string_view name);
BodyLayout read_body_json(const std::filesystem::path& path);

// The layout for a video folder: read_body_json(video_dir / "body.json") when that file
// exists, else the SMPL defaults.
BodyLayout body_layout_for(const std::filesystem::path& video_dir);

}  // namespace hoifit
