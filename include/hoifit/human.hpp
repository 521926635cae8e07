// hoifit: the human side of the energy, solved once per video (REFERENCE.md §2, §4).
//
// The human fit term of the reference,
//   E_h(x_h^t) = mean_{v, k} n (p_vk - pi_k(a m_v + x_h^t))^2,   n = 1 / (0.5 (W + H)),
// (p: smplv2d in full-resolution pixels, m: the smplmesh vertices, a = height_cm /
// reference_height, pi the full-resolution pinhole projection with the principal point at the
// frame centre) depends only on the per-frame human translation x_h^t, and every other term
// uses the human as a constant, so it is minimised here, frame by frame, before the search
// (Levenberg-Marquardt in double from a closed-form initial guess), and shared by all
// combinations. The reference instead runs Adam on it jointly with the object for 200
// iterations from (0, 0, 250) cm, which leaves it short of the minimum on some frames.
#pragma once
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "hoifit/pose.hpp"
#include "hoifit/video.hpp"

namespace hoifit {

struct HumanTrack {
  // Per frame; nullopt for a frame without a person.
  std::vector<std::optional<Vec3d>> translation_cm;  // x_h^t
  std::array<std::vector<std::optional<Vec3d>>, 2> palm_cm;  // [Hand] posed palm vertex
  std::vector<std::optional<Vec3d>> facing;  // unit facing normal (REFERENCE.md §2)
  std::vector<std::optional<Vec3d>> ground;  // unit ground normal
  std::vector<double> fit_error;             // E_h at the solution (0 without a person)
  double scale = 1.0;                        // a: mesh units -> cm
};

// Which joints give the ground normal. Reference: toes and ankles (REFERENCE.md §2); the
// ankles are ~8 cm above the floor, so the normal leans back ~15 degrees from the floor's
// (measured on the synthetic mannequin, whose joints sit where SMPL's do). Heels: toes and
// heels, all on the floor (not the search's default: SearchOptions::ground).
enum class GroundMode { Reference, Heels };
// The modes' names (hoifit fit --ground, result.json's settings), in enum order; the first is
// the default.
inline const std::vector<std::string> kGroundNames = {"reference", "heels"};

// fx, fy: full-resolution focal lengths. Throws Error (BadInput) naming the frame when a
// frame's body cannot be placed (e.g. all its 2D vertices coincide).
HumanTrack fit_human(const Video& video, double fx, double fy,
                     GroundMode ground = GroundMode::Reference);

// The reference's human term for one frame at translation x (cm), for tests.
double human_fit_energy(const HumanFrame& human, double scale, const Vec3d& x, double fx,
                        double fy, double cx, double cy, double normalize);

// The facing and ground normals of a frame's 49 joints (REFERENCE.md §2); nullopt when a
// cross product vanishes.
std::optional<Vec3d> body_facing_normal(const std::vector<std::array<float, 3>>& joints,
                                        const BodyJoints& names);
std::optional<Vec3d> body_ground_normal(const std::vector<std::array<float, 3>>& joints,
                                        const BodyJoints& names,
                                        GroundMode mode = GroundMode::Reference);

}  // namespace hoifit
