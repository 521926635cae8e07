// hoifit: the differentiable pose of an articulated model, and its analytic gradients.
//
// A posed vertex, in the OpenCV camera frame (cm):
//
//     V_i = R * Psi(s ⊙ F v_i) + x,        F = diag(1, -1, -1)
//
// v_i is the CAD vertex (y up, z front); F turns it into the camera frame (a 180 degree
// turn about x, REFERENCE.md §2), and the same F turns the joint origins and axes:
// o' = F o, a' = F a. Then, for a vertex of movable part k with joint (o', a') and motion
// theta_k (p = s ⊙ F v, the scaled vertex):
//   revolute:  Psi(p) = Q(a', theta_k) (p - s ⊙ o') + s ⊙ o'
//   prismatic: Psi(p) = p + theta_k a'
//   base:      Psi(p) = p
// These follow the D3D-HOI reference (facebookresearch/d3d-hoi, optimization/model.py,
// JOHMRModel.forward, steps 1 to 4; utils.py, rotation_matrix_batch):
//   - the vertices and the rotation origin are both multiplied by s; the axis is NOT scaled
//     (it stays the flipped unit direction, also under a non-uniform s);
//   - a prismatic offset is theta_k * a' added after scaling, so theta_k is a length in
//     posed units (cm), not in model units (the reference moves by part_motion * 100);
//     note that Joint's prismatic limits are in model units: the reference's range term
//     compares its raw parameter part_motion = theta_k / 100 with them directly;
//   - Q(a, theta) is the right-handed rotation by theta radians about the unit axis a
//     (Rodrigues; the reference's Euler-Rodrigues matrix is the same one), so positive
//     theta turns counter-clockwise when looking against a;
//   - only the vertices of the part move (the reference moves one part per fit; here every
//     movable part has its own theta, and a fit of one part leaves the others at 0).
//
// R comes from the continuous 6D representation (Zhou et al. 2019) as PyTorch3D's
// rotation_6d_to_matrix computes it, which the reference uses: r6 = (a1, a2),
// b1 = a1 / |a1|, b2 = (a2 - (b1·a2) b1) / |...|, b3 = b1 × b2, and b1, b2, b3 are the ROWS
// of R (torch.stack(..., dim=-2)); matrix_to_rotation_6d keeps the first two rows. The
// reference applies R to column vectors (bmm(R, v^T)), as V = R q above. So r6 holds the
// first two rows of R (REFERENCE.md §2 says "first two columns": that is R's transpose;
// the rows are what produced the paper's numbers). Like torch's F.normalize, a norm below
// 1e-12 is clamped to 1e-12, so a zero input gives a degenerate R, never NaN.
//
// Precision: all math is in double. pose_vertices writes float (the renderer's input) and
// pose_vjp reads float gradients (the renderer's output) and accumulates in double.
#pragma once
#include <array>
#include <cstddef>
#include <span>
#include <vector>

#include "hoifit/model.hpp"
#include "hoifit/raster.hpp"

namespace hoifit {

using Vec3d = std::array<double, 3>;
using Mat3d = std::array<std::array<double, 3>, 3>;  // m[row][column]

// The parameters of one posed object. The same struct holds gradients (pose_vjp).
struct ObjectPose {
  std::array<double, 6> r6{1, 0, 0, 0, 1, 0};  // rotation, 6D (first two rows of R)
  Vec3d x{};                                   // translation, cm
  Vec3d s{1, 1, 1};                            // per-axis scale (model units -> cm)
  std::vector<double> theta;  // per movable part: radians (revolute) or cm (prismatic)
};

// Flat parameter layout, e.g. for an optimiser or finite differences: r6[0..5], x[0..2],
// s[0..2], theta[0..k-1].
inline constexpr std::size_t kPoseGlobalParameters = 12;
std::vector<double> pack_pose(const ObjectPose& pose);
// `values` must hold at least kPoseGlobalParameters numbers; the rest become theta.
ObjectPose unpack_pose(std::span<const double> values);

// The CAD -> camera frame flip F (y and z negated).
constexpr Vec3d cad_to_camera(const Vec3d& v) { return {v[0], -v[1], -v[2]}; }

// R from the 6D representation (PyTorch3D's rotation_6d_to_matrix, rows b1, b2, b3).
Mat3d rotation_from_6d(const std::array<double, 6>& r6);
// The first two rows of R: rotation_from_6d(rotation_6d_from_matrix(R)) == R for a rotation.
std::array<double, 6> rotation_6d_from_matrix(const Mat3d& rotation);
// Vector-Jacobian product of rotation_from_6d: given dE/dR (same layout as R), dE/dr6.
std::array<double, 6> rotation_6d_vjp(const std::array<double, 6>& r6, const Mat3d& dE_dR);
// The right-handed rotation by `angle` radians about the unit vector `axis`.
Mat3d rotation_about_axis(const Vec3d& axis, double angle);

// Poses every vertex of `model`: out holds 3 floats per vertex (x, y, z), the renderer's
// layout. Error (Internal) when pose.theta.size() != model.movable_count() or out.size() !=
// 3 * model.vertices.size().
void pose_vertices(const ArticulatedModel& model, const ObjectPose& pose, std::span<float> out);
std::vector<float> pose_vertices(const ArticulatedModel& model, const ObjectPose& pose);

// The vector-Jacobian product: given dE/dV (3 floats per vertex, the layout of
// pose_vertices), dE/d(r6, x, s, theta), in one pass over the vertices (no Jacobian
// matrices). The same errors as pose_vertices, for grad_vertices.
ObjectPose pose_vjp(const ArticulatedModel& model, const ObjectPose& pose,
                    std::span<const float> grad_vertices);

// A full-resolution pinhole camera: u = fx X / Z + cx, v = fy Y / Z + cy (pixels).
struct PinholeCamera {
  double fx = 1, fy = 1, cx = 0, cy = 0;
};

// pose_vertices, also returning the sums over all vertices of the projected u and v
// (computed in double from the double-precision posed vertices; the optimiser's
// mask-centre term).
std::array<double, 2> pose_vertices_projected(const ArticulatedModel& model,
                                              const ObjectPose& pose, const PinholeCamera& camera,
                                              std::span<float> out);
// pose_vjp where every vertex's gradient is grad_vertices[i] + du dU_i/dV_i + dv dV_i/dV_i
// (U_i, V_i its projection by `camera`; du, dv = dE/d(sum U), dE/d(sum V)): the renderer's
// gradient and the mask-centre term's in one pass, the latter in double.
ObjectPose pose_vjp(const ArticulatedModel& model, const ObjectPose& pose,
                    std::span<const float> grad_vertices, const PinholeCamera& camera, double du,
                    double dv);

// --- The posed path (Rasterizer::render_posed) ----------------------------------------
// Every vertex of part k is affine in its CAD vertex v: V = A_k v + b_k, with
// D = diag(s) F (F = diag(1, -1, -1)), a' = F axis, o' = F origin, os = s ⊙ o':
//   base:      A = R D,     b = x
//   prismatic: A = R D,     b = x + theta_k R a'
//   revolute:  A = R Q_k D, b = R (os - Q_k os) + x,   Q_k = Q(a', theta_k)

// The renderer's model of `model`: topology, CAD vertices as rest vertices, parts.
RasterModel posed_raster_model(const ArticulatedModel& model);
// The maps [A_k | b_k] of every part, in part order (parts[k]: movable parts, base last).
std::vector<AffineMap> part_affine_maps(const ArticulatedModel& model, const ObjectPose& pose);
// The chain from the maps to the pose: given dE/d[A_k | b_k] per part (part order),
// dE/d(r6, x, s, theta). With grad_maps[k] = PartSums::grad of part k this equals pose_vjp.
ObjectPose pose_grad_from_maps(const ArticulatedModel& model, const ObjectPose& pose,
                               std::span<const AffineMap> grad_maps);

// One posed vertex in double (contact vertices, tests).
Vec3d pose_vertex(const ArticulatedModel& model, const ObjectPose& pose, uint32_t vertex);
// dV/dp for one vertex: one column dV/dp_j per parameter, in the pack_pose layout.
std::vector<Vec3d> pose_vertex_jacobian(const ArticulatedModel& model, const ObjectPose& pose,
                                        uint32_t vertex);

}  // namespace hoifit
