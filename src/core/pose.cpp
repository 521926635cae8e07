// The differentiable pose (see pose.hpp for the formula and the reference's conventions).
//
// Notation, per vertex: c = F v (flipped CAD vertex), p = s ⊙ c, q = Psi(p) (part motion
// applied, before the global rotation), V = R q + x; g = dE/dV and h = R^T g = dE/dq.
// Per revolute part: o = F origin, os = s ⊙ o, a = F axis, d = c - o (so p - os = s ⊙ d),
// w = q - os = Q (s ⊙ d). The gradients used below:
//   dE/dx     = sum g
//   dE/dR     = sum g q^T                         (then through Gram-Schmidt to r6)
//   dE/ds_j   = sum h_j c_j                       (base and prismatic vertices)
//             = sum (Q^T h)_j d_j + h_j o_j       (revolute: q = Q (s ⊙ d) + s ⊙ o)
//   dE/dtheta = sum h · a                         (prismatic)
//             = sum h · (a × w) = a · sum w × h   (revolute: dQ/dtheta = [a]x Q)
#include "hoifit/pose.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "hoifit/error.hpp"

namespace hoifit {

namespace {

// F.normalize's clamp of the norm.
constexpr double kNormalizeEps = 1e-12;

double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

Vec3d cross(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

Vec3d add(const Vec3d& a, const Vec3d& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3d scaled(const Vec3d& a, double k) { return {a[0] * k, a[1] * k, a[2] * k}; }
Vec3d hadamard(const Vec3d& a, const Vec3d& b) { return {a[0] * b[0], a[1] * b[1], a[2] * b[2]}; }

Vec3d mul(const Mat3d& m, const Vec3d& v) { return {dot(m[0], v), dot(m[1], v), dot(m[2], v)}; }

Vec3d mul_transposed(const Mat3d& m, const Vec3d& v) {
  return {m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
          m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
          m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2]};
}

// m += a b^T
void add_outer(Mat3d& m, const Vec3d& a, const Vec3d& b) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m[r][c] += a[r] * b[c];
  }
}

Vec3d normalized(const Vec3d& v) {
  return scaled(v, 1.0 / std::max(std::sqrt(dot(v, v)), kNormalizeEps));
}

// dE/dv of b = normalized(v), given gb = dE/db.
Vec3d normalized_vjp(const Vec3d& v, const Vec3d& gb) {
  const double norm = std::sqrt(dot(v, v));
  if (norm <= kNormalizeEps) return scaled(gb, 1.0 / kNormalizeEps);
  const Vec3d b = scaled(v, 1.0 / norm);
  return scaled(sub(gb, scaled(b, dot(b, gb))), 1.0 / norm);
}

Vec3d vertex_position(const ArticulatedModel& model, uint32_t vertex) {
  const std::array<float, 3>& v = model.vertices[vertex];
  return cad_to_camera({v[0], v[1], v[2]});
}

// The motion of one part for one pose, in the flipped frame.
struct PartMotion {
  bool moves = false;  // false for the base
  JointType type = JointType::Revolute;
  Vec3d origin{};         // o = F origin (unscaled)
  Vec3d origin_scaled{};  // os = s ⊙ o
  Vec3d axis{};           // a = F axis
  double theta = 0.0;
  Mat3d rotation{};  // Q(a, theta), revolute only
};

PartMotion part_motion(const ArticulatedModel& model, const ObjectPose& pose, const Part& part) {
  PartMotion motion;
  if (part.joint < 0) return motion;
  const Joint& joint = model.joints[static_cast<std::size_t>(part.joint)];
  motion.moves = true;
  motion.type = joint.type;
  motion.origin = cad_to_camera(joint.origin);
  motion.origin_scaled = hadamard(pose.s, motion.origin);
  motion.axis = cad_to_camera(joint.axis);
  motion.theta = pose.theta[static_cast<std::size_t>(part.joint)];
  if (joint.type == JointType::Revolute) {
    motion.rotation = rotation_about_axis(motion.axis, motion.theta);
  }
  return motion;
}

// q = Psi(s ⊙ c) for a vertex of the part.
Vec3d apply_motion(const PartMotion& motion, const Vec3d& s, const Vec3d& c) {
  const Vec3d p = hadamard(s, c);
  if (!motion.moves) return p;
  if (motion.type == JointType::Prismatic) return add(p, scaled(motion.axis, motion.theta));
  return add(mul(motion.rotation, sub(p, motion.origin_scaled)), motion.origin_scaled);
}

void check_theta(const ArticulatedModel& model, const ObjectPose& pose, const char* caller) {
  if (pose.theta.size() != model.movable_count()) {
    throw internal_error(std::string(caller) + ": " + std::to_string(pose.theta.size()) +
                         " part motions for a model with " + std::to_string(model.movable_count()) +
                         " movable parts");
  }
}

void check_span(const ArticulatedModel& model, std::size_t size, const char* caller) {
  if (size != 3 * model.vertices.size()) {
    throw internal_error(std::string(caller) + ": " + std::to_string(size) + " floats for " +
                         std::to_string(model.vertices.size()) + " vertices");
  }
}

void check_vertex(const ArticulatedModel& model, uint32_t vertex, const char* caller) {
  if (vertex >= model.vertices.size()) {
    throw internal_error(std::string(caller) + ": vertex " + std::to_string(vertex) +
                         " out of range");
  }
}

const Part& part_of(const ArticulatedModel& model, uint32_t vertex) {
  const auto it =
      std::upper_bound(model.parts.begin(), model.parts.end(), vertex,
                       [](uint32_t v, const Part& part) { return v < part.vertex_end; });
  if (it == model.parts.end()) throw internal_error("pose: the parts do not cover the vertices");
  return *it;
}

}  // namespace

std::vector<double> pack_pose(const ObjectPose& pose) {
  std::vector<double> values(pose.r6.begin(), pose.r6.end());
  values.insert(values.end(), pose.x.begin(), pose.x.end());
  values.insert(values.end(), pose.s.begin(), pose.s.end());
  values.insert(values.end(), pose.theta.begin(), pose.theta.end());
  return values;
}

ObjectPose unpack_pose(std::span<const double> values) {
  if (values.size() < kPoseGlobalParameters) {
    throw internal_error("unpack_pose: " + std::to_string(values.size()) +
                         " values, need at least " + std::to_string(kPoseGlobalParameters));
  }
  ObjectPose pose;
  std::copy_n(values.begin(), 6, pose.r6.begin());
  std::copy_n(values.begin() + 6, 3, pose.x.begin());
  std::copy_n(values.begin() + 9, 3, pose.s.begin());
  pose.theta.assign(values.begin() + kPoseGlobalParameters, values.end());
  return pose;
}

Mat3d rotation_from_6d(const std::array<double, 6>& r6) {
  const Vec3d a1{r6[0], r6[1], r6[2]};
  const Vec3d a2{r6[3], r6[4], r6[5]};
  const Vec3d b1 = normalized(a1);
  const Vec3d b2 = normalized(sub(a2, scaled(b1, dot(b1, a2))));
  return {b1, b2, cross(b1, b2)};
}

std::array<double, 6> rotation_6d_from_matrix(const Mat3d& rotation) {
  return {rotation[0][0], rotation[0][1], rotation[0][2],
          rotation[1][0], rotation[1][1], rotation[1][2]};
}

std::array<double, 6> rotation_6d_vjp(const std::array<double, 6>& r6, const Mat3d& dE_dR) {
  // Forward again (cheap), then back through b3 = b1 x b2, b2 = normalized(u2),
  // u2 = a2 - (b1·a2) b1 and b1 = normalized(a1).
  const Vec3d a1{r6[0], r6[1], r6[2]};
  const Vec3d a2{r6[3], r6[4], r6[5]};
  const Vec3d b1 = normalized(a1);
  const double b1_dot_a2 = dot(b1, a2);
  const Vec3d u2 = sub(a2, scaled(b1, b1_dot_a2));
  const Vec3d b2 = normalized(u2);

  const Vec3d& g_b3 = dE_dR[2];
  // E = g_b3 · (b1 x b2) = b1 · (b2 x g_b3) = b2 · (g_b3 x b1).
  Vec3d g_b1 = add(dE_dR[0], cross(b2, g_b3));
  const Vec3d g_b2 = add(dE_dR[1], cross(g_b3, b1));
  const Vec3d g_u2 = normalized_vjp(u2, g_b2);
  const double b1_dot_gu2 = dot(b1, g_u2);
  const Vec3d g_a2 = sub(g_u2, scaled(b1, b1_dot_gu2));
  g_b1 = sub(g_b1, add(scaled(g_u2, b1_dot_a2), scaled(a2, b1_dot_gu2)));
  const Vec3d g_a1 = normalized_vjp(a1, g_b1);
  return {g_a1[0], g_a1[1], g_a1[2], g_a2[0], g_a2[1], g_a2[2]};
}

Mat3d rotation_about_axis(const Vec3d& axis, double angle) {
  // Rodrigues: Q = cos I + sin [a]x + (1 - cos) a a^T.
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  const double t = 1.0 - c;
  const double x = axis[0], y = axis[1], z = axis[2];
  return {{{c + t * x * x, t * x * y - s * z, t * x * z + s * y},
           {t * x * y + s * z, c + t * y * y, t * y * z - s * x},
           {t * x * z - s * y, t * y * z + s * x, c + t * z * z}}};
}

void pose_vertices(const ArticulatedModel& model, const ObjectPose& pose, std::span<float> out) {
  // The projected sums are a by-product (two divisions per vertex); they are dropped.
  pose_vertices_projected(model, pose, PinholeCamera{}, out);
}

std::vector<float> pose_vertices(const ArticulatedModel& model, const ObjectPose& pose) {
  std::vector<float> out(3 * model.vertices.size());
  pose_vertices(model, pose, out);
  return out;
}

namespace {

// pose_vjp, with an optional projected-sum gradient added to every vertex's (see pose.hpp).
ObjectPose pose_vjp_impl(const ArticulatedModel& model, const ObjectPose& pose,
                         std::span<const float> grad_vertices, const PinholeCamera* camera,
                         double du, double dv) {
  check_theta(model, pose, "pose_vjp");
  check_span(model, grad_vertices.size(), "pose_vjp");
  const Mat3d rotation = rotation_from_6d(pose.r6);

  ObjectPose grad;
  grad.s = {0, 0, 0};
  grad.theta.assign(model.movable_count(), 0.0);
  Mat3d grad_rotation{};  // sum g q^T
  for (const Part& part : model.parts) {
    const PartMotion motion = part_motion(model, pose, part);
    const bool revolute = motion.moves && motion.type == JointType::Revolute;
    // Revolute sums: sum h, sum h d^T and sum w x h.
    Vec3d sum_h{};
    Mat3d sum_h_d{};
    Vec3d sum_w_cross_h{};
    for (uint32_t v = part.vertex_begin; v < part.vertex_end; ++v) {
      Vec3d g{grad_vertices[3 * v], grad_vertices[3 * v + 1], grad_vertices[3 * v + 2]};
      const Vec3d c = vertex_position(model, v);
      const Vec3d q = apply_motion(motion, pose.s, c);
      if (camera != nullptr) {
        // u = fx X / Z + cx, v = fy Y / Z + cy.
        const Vec3d posed = add(mul(rotation, q), pose.x);
        const double inv_z = 1.0 / posed[2];
        g[0] += du * camera->fx * inv_z;
        g[1] += dv * camera->fy * inv_z;
        g[2] -= (du * camera->fx * posed[0] + dv * camera->fy * posed[1]) * inv_z * inv_z;
      }
      const Vec3d h = mul_transposed(rotation, g);
      grad.x = add(grad.x, g);
      add_outer(grad_rotation, g, q);
      if (revolute) {
        sum_h = add(sum_h, h);
        add_outer(sum_h_d, h, sub(c, motion.origin));
        sum_w_cross_h = add(sum_w_cross_h, cross(sub(q, motion.origin_scaled), h));
      } else {
        grad.s = add(grad.s, hadamard(h, c));
        if (motion.moves) grad.theta[static_cast<std::size_t>(part.joint)] += dot(h, motion.axis);
      }
    }
    if (revolute) {
      // sum_i (Q^T h_i)_j d_ij = sum_m Q_mj (sum_i h_im d_ij).
      for (int j = 0; j < 3; ++j) {
        double through_rotation = 0.0;
        for (int m = 0; m < 3; ++m) through_rotation += motion.rotation[m][j] * sum_h_d[m][j];
        grad.s[j] += through_rotation + sum_h[j] * motion.origin[j];
      }
      grad.theta[static_cast<std::size_t>(part.joint)] = dot(motion.axis, sum_w_cross_h);
    }
  }
  grad.r6 = rotation_6d_vjp(pose.r6, grad_rotation);
  return grad;
}

}  // namespace

ObjectPose pose_vjp(const ArticulatedModel& model, const ObjectPose& pose,
                    std::span<const float> grad_vertices) {
  return pose_vjp_impl(model, pose, grad_vertices, nullptr, 0.0, 0.0);
}

ObjectPose pose_vjp(const ArticulatedModel& model, const ObjectPose& pose,
                    std::span<const float> grad_vertices, const PinholeCamera& camera, double du,
                    double dv) {
  return pose_vjp_impl(model, pose, grad_vertices, &camera, du, dv);
}

std::array<double, 2> pose_vertices_projected(const ArticulatedModel& model,
                                              const ObjectPose& pose, const PinholeCamera& camera,
                                              std::span<float> out) {
  check_theta(model, pose, "pose_vertices");
  check_span(model, out.size(), "pose_vertices");
  const Mat3d rotation = rotation_from_6d(pose.r6);
  std::array<double, 2> sums{0.0, 0.0};
  for (const Part& part : model.parts) {
    const PartMotion motion = part_motion(model, pose, part);
    for (uint32_t v = part.vertex_begin; v < part.vertex_end; ++v) {
      const Vec3d posed =
          add(mul(rotation, apply_motion(motion, pose.s, vertex_position(model, v))), pose.x);
      for (int i = 0; i < 3; ++i) out[3 * v + i] = static_cast<float>(posed[i]);
      sums[0] += camera.fx * posed[0] / posed[2] + camera.cx;
      sums[1] += camera.fy * posed[1] / posed[2] + camera.cy;
    }
  }
  return sums;
}

// --- The posed path --------------------------------------------------------------------
// Notation as in pose.hpp: D = diag(d), d = s ⊙ f with f = (1, -1, -1) (F's diagonal), so
// that A = R D (base, prismatic) or A = R Q D (revolute), i.e. A[r][c] = M[r][c] d_c with
// M = R or R Q. AffineMap layout: A[r][c] at 4 r + c, b[r] at 4 r + 3.

RasterModel posed_raster_model(const ArticulatedModel& model) {
  RasterModel out;
  out.vertex_count = uint32_t(model.vertices.size());
  out.triangles = model.triangles;
  out.rest = model.vertices;
  for (const Part& part : model.parts) out.part_end.push_back(part.vertex_end);
  return out;
}

std::vector<AffineMap> part_affine_maps(const ArticulatedModel& model, const ObjectPose& pose) {
  check_theta(model, pose, "part_affine_maps");
  const Mat3d rotation = rotation_from_6d(pose.r6);
  const Vec3d d = hadamard(pose.s, cad_to_camera({1, 1, 1}));
  std::vector<AffineMap> maps;
  maps.reserve(model.parts.size());
  for (const Part& part : model.parts) {
    const PartMotion motion = part_motion(model, pose, part);
    Mat3d m = rotation;  // A = M D
    Vec3d b = pose.x;
    if (motion.moves && motion.type == JointType::Prismatic) {
      b = add(b, scaled(mul(rotation, motion.axis), motion.theta));
    } else if (motion.moves) {
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          m[r][c] = rotation[r][0] * motion.rotation[0][c] +
                    rotation[r][1] * motion.rotation[1][c] + rotation[r][2] * motion.rotation[2][c];
      const Vec3d& os = motion.origin_scaled;
      b = add(b, mul(rotation, sub(os, mul(motion.rotation, os))));
    }
    AffineMap map{};
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) map[4 * r + c] = m[r][c] * d[c];
      map[4 * r + 3] = b[r];
    }
    maps.push_back(map);
  }
  return maps;
}

ObjectPose pose_grad_from_maps(const ArticulatedModel& model, const ObjectPose& pose,
                               std::span<const AffineMap> grad_maps) {
  check_theta(model, pose, "pose_grad_from_maps");
  if (grad_maps.size() != model.parts.size())
    throw internal_error("pose_grad_from_maps: " + std::to_string(grad_maps.size()) +
                         " maps for " + std::to_string(model.parts.size()) + " parts");
  const Mat3d rotation = rotation_from_6d(pose.r6);
  const Vec3d f = cad_to_camera({1, 1, 1});
  const Vec3d d = hadamard(pose.s, f);
  ObjectPose grad;
  grad.s = {0, 0, 0};
  grad.theta.assign(model.movable_count(), 0.0);
  Mat3d grad_rotation{};
  for (std::size_t k = 0; k < model.parts.size(); ++k) {
    const Part& part = model.parts[k];
    const AffineMap& gm = grad_maps[k];
    Mat3d gA;  // dE/dA
    Vec3d gb;  // dE/db
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) gA[r][c] = gm[4 * r + c];
      gb[r] = gm[4 * r + 3];
    }
    grad.x = add(grad.x, gb);  // b = x + ...
    const PartMotion motion = part_motion(model, pose, part);
    if (!motion.moves || motion.type == JointType::Prismatic) {
      // A[r][c] = R[r][c] d_c: dR[r][c] += gA[r][c] d_c, ds_c += f_c sum_r R[r][c] gA[r][c].
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) {
          grad_rotation[r][c] += gA[r][c] * d[c];
          grad.s[c] += f[c] * rotation[r][c] * gA[r][c];
        }
      if (motion.moves) {
        // b = x + theta R a': dR += theta gb a'^T, dtheta = gb · R a'.
        add_outer(grad_rotation, scaled(gb, motion.theta), motion.axis);
        grad.theta[static_cast<std::size_t>(part.joint)] += dot(gb, mul(rotation, motion.axis));
      }
      continue;
    }
    // Revolute: A = R Q D, b = R w + x with w = os - Q os, os = s ⊙ o'.
    const Mat3d& Q = motion.rotation;
    const Vec3d& os = motion.origin_scaled;
    Mat3d gQ{};  // dE/dQ
    // From A[r][c] = sum_m R[r][m] Q[m][c] d_c:
    //   dR[r][m] += sum_c gA[r][c] Q[m][c] d_c, dQ[m][c] += sum_r R[r][m] gA[r][c] d_c,
    //   ds_c += f_c sum_r (R Q)[r][c] gA[r][c].
    for (int r = 0; r < 3; ++r)
      for (int m = 0; m < 3; ++m)
        for (int c = 0; c < 3; ++c) {
          grad_rotation[r][m] += gA[r][c] * Q[m][c] * d[c];
          gQ[m][c] += rotation[r][m] * gA[r][c] * d[c];
        }
    for (int c = 0; c < 3; ++c) {
      double through = 0.0;
      for (int r = 0; r < 3; ++r) {
        const double rq =
            rotation[r][0] * Q[0][c] + rotation[r][1] * Q[1][c] + rotation[r][2] * Q[2][c];
        through += rq * gA[r][c];
      }
      grad.s[c] += f[c] * through;
    }
    // From b: dR += gb w^T; with h = R^T gb: dos = h - Q^T h (ds_c += dos_c o'_c),
    // dQ += -h os^T.
    add_outer(grad_rotation, gb, sub(os, mul(Q, os)));
    const Vec3d h = mul_transposed(rotation, gb);
    const Vec3d dos = sub(h, mul_transposed(Q, h));
    for (int c = 0; c < 3; ++c) grad.s[c] += dos[c] * motion.origin[c];
    add_outer(gQ, scaled(h, -1.0), os);
    // dQ/dtheta = [a']x Q: dtheta = sum_{m,c} gQ[m][c] (a' x Q column c)_m.
    double dtheta = 0.0;
    for (int c = 0; c < 3; ++c) {
      const Vec3d column{Q[0][c], Q[1][c], Q[2][c]};
      const Vec3d turned = cross(motion.axis, column);
      for (int m = 0; m < 3; ++m) dtheta += gQ[m][c] * turned[m];
    }
    grad.theta[static_cast<std::size_t>(part.joint)] += dtheta;
  }
  grad.r6 = rotation_6d_vjp(pose.r6, grad_rotation);
  return grad;
}

Vec3d pose_vertex(const ArticulatedModel& model, const ObjectPose& pose, uint32_t vertex) {
  check_theta(model, pose, "pose_vertex");
  check_vertex(model, vertex, "pose_vertex");
  const PartMotion motion = part_motion(model, pose, part_of(model, vertex));
  return add(
      mul(rotation_from_6d(pose.r6), apply_motion(motion, pose.s, vertex_position(model, vertex))),
      pose.x);
}

std::vector<Vec3d> pose_vertex_jacobian(const ArticulatedModel& model, const ObjectPose& pose,
                                        uint32_t vertex) {
  check_theta(model, pose, "pose_vertex_jacobian");
  check_vertex(model, vertex, "pose_vertex_jacobian");
  const Part& part = part_of(model, vertex);
  const PartMotion motion = part_motion(model, pose, part);
  const Mat3d rotation = rotation_from_6d(pose.r6);
  const Vec3d c = vertex_position(model, vertex);
  const Vec3d q = apply_motion(motion, pose.s, c);
  std::vector<Vec3d> columns(kPoseGlobalParameters + model.movable_count(), Vec3d{});

  // r6: row m of dV/dr6 is the VJP of E = V_m, whose dE/dR is e_m q^T.
  for (int m = 0; m < 3; ++m) {
    Mat3d e_m_q{};
    e_m_q[m] = q;
    const std::array<double, 6> row = rotation_6d_vjp(pose.r6, e_m_q);
    for (int j = 0; j < 6; ++j) columns[j][m] = row[j];
  }
  for (int j = 0; j < 3; ++j) columns[6 + j][j] = 1.0;  // x
  const bool revolute = motion.moves && motion.type == JointType::Revolute;
  for (int j = 0; j < 3; ++j) {  // s_j: dq/ds_j, then R
    Vec3d dq{};
    if (revolute) {
      Vec3d e_j{};
      e_j[j] = c[j] - motion.origin[j];
      dq = mul(motion.rotation, e_j);
      dq[j] += motion.origin[j];
    } else {
      dq[j] = c[j];
    }
    columns[9 + j] = mul(rotation, dq);
  }
  if (motion.moves) {
    const Vec3d dq = revolute ? cross(motion.axis, sub(q, motion.origin_scaled)) : motion.axis;
    columns[kPoseGlobalParameters + static_cast<std::size_t>(part.joint)] = mul(rotation, dq);
  }
  return columns;
}

}  // namespace hoifit
