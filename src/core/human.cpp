// The human track (human.hpp): the human fit solved per frame, palms and body normals.
#include "hoifit/human.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "hoifit/error.hpp"

namespace hoifit {
namespace {

Vec3d sub3(const std::array<float, 3>& a, const std::array<float, 3>& b) {
  return {double(a[0]) - b[0], double(a[1]) - b[1], double(a[2]) - b[2]};
}
Vec3d cross3(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot3(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Solves m x = b for a symmetric positive definite 3x3 m (Cramer's rule; the damped normal
// equations are well conditioned). Returns zeros for a singular m.
Vec3d solve3(const Mat3d& m, const Vec3d& b) {
  const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                     m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                     m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  if (!(std::abs(det) > 0) || !std::isfinite(det)) return {0, 0, 0};
  Vec3d x{};
  for (int k = 0; k < 3; ++k) {
    Mat3d mk = m;
    for (int r = 0; r < 3; ++r) mk[r][k] = b[r];
    x[k] = (mk[0][0] * (mk[1][1] * mk[2][2] - mk[1][2] * mk[2][1]) -
            mk[0][1] * (mk[1][0] * mk[2][2] - mk[1][2] * mk[2][0]) +
            mk[0][2] * (mk[1][0] * mk[2][1] - mk[1][1] * mk[2][0])) /
           det;
  }
  return x;
}

// n = (a1 - a0) x (b1 - b0), normalised, flipped to agree with (c1 - c0).
std::optional<Vec3d> oriented_normal(const std::vector<std::array<float, 3>>& j, uint32_t a1,
                                     uint32_t a0, uint32_t b1, uint32_t b0, uint32_t c1,
                                     uint32_t c0) {
  const uint32_t n = static_cast<uint32_t>(j.size());
  if (a1 >= n || a0 >= n || b1 >= n || b0 >= n || c1 >= n || c0 >= n) return std::nullopt;
  Vec3d normal = cross3(sub3(j[a1], j[a0]), sub3(j[b1], j[b0]));
  const double length = std::sqrt(dot3(normal, normal));
  if (!(length > 1e-12) || !std::isfinite(length)) return std::nullopt;
  for (double& value : normal) value /= length;
  if (dot3(normal, sub3(j[c1], j[c0])) < 0) {
    for (double& value : normal) value = -value;
  }
  return normal;
}

struct FrameFit {
  const HumanFrame& human;
  double scale, fx, fy, cx, cy;

  // Sum of squared residuals at x (inf when a vertex is at or behind the camera).
  double sum_squares(const Vec3d& x) const {
    double sum = 0.0;
    for (std::size_t v = 0; v < human.mesh_vertices.size(); ++v) {
      const auto& m = human.mesh_vertices[v];
      const double px = scale * m[0] + x[0], py = scale * m[1] + x[1], pz = scale * m[2] + x[2];
      if (!(pz > 1e-3)) return std::numeric_limits<double>::infinity();
      const double ru = human.vertices_2d[v][0] - (fx * px / pz + cx);
      const double rv = human.vertices_2d[v][1] - (fy * py / pz + cy);
      sum += ru * ru + rv * rv;
    }
    return sum;
  }

  // J^T J and J^T r of the residuals at x.
  void normal_equations(const Vec3d& x, Mat3d& jtj, Vec3d& jtr) const {
    jtj = Mat3d{};
    jtr = Vec3d{};
    for (std::size_t v = 0; v < human.mesh_vertices.size(); ++v) {
      const auto& m = human.mesh_vertices[v];
      const double px = scale * m[0] + x[0], py = scale * m[1] + x[1], pz = scale * m[2] + x[2];
      const double iz = 1.0 / pz;
      const double ru = human.vertices_2d[v][0] - (fx * px * iz + cx);
      const double rv = human.vertices_2d[v][1] - (fy * py * iz + cy);
      // Residual derivatives d r / d x = - d pi / d x.
      const Vec3d ju{-fx * iz, 0.0, fx * px * iz * iz};
      const Vec3d jv{0.0, -fy * iz, fy * py * iz * iz};
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) jtj[a][b] += ju[a] * ju[b] + jv[a] * jv[b];
        jtr[a] += ju[a] * ru + jv[a] * rv;
      }
    }
  }

  // A closed-form start: depth from the ratio of 3D to 2D spread, x and y from the centroids.
  Vec3d initial_guess() const {
    const std::size_t count = human.mesh_vertices.size();
    double c3[3] = {0, 0, 0}, c2[2] = {0, 0};
    for (std::size_t v = 0; v < count; ++v) {
      for (int k = 0; k < 3; ++k) c3[k] += scale * human.mesh_vertices[v][k];
      for (int k = 0; k < 2; ++k) c2[k] += human.vertices_2d[v][k];
    }
    for (double& value : c3) value /= double(count);
    for (double& value : c2) value /= double(count);
    double spread3 = 0, spread2 = 0;
    for (std::size_t v = 0; v < count; ++v) {
      for (int k = 0; k < 2; ++k) {
        const double d3 = scale * human.mesh_vertices[v][k] - c3[k];
        const double d2 = (human.vertices_2d[v][k] - c2[k]) / (k == 0 ? fx : fy);
        spread3 += d3 * d3;
        spread2 += d2 * d2;
      }
    }
    if (!(spread2 > 0) || !(spread3 > 0)) return {0, 0, 250};
    const double depth = std::sqrt(spread3 / spread2);
    return {(c2[0] - cx) * depth / fx - c3[0], (c2[1] - cy) * depth / fy - c3[1], depth - c3[2]};
  }

  Vec3d solve() const {
    Vec3d x = initial_guess();
    double energy = sum_squares(x);
    if (!std::isfinite(energy)) {
      x = {0, 0, 250};
      energy = sum_squares(x);
    }
    double lambda = 1e-3;
    for (int iteration = 0; iteration < 200; ++iteration) {
      Mat3d jtj;
      Vec3d jtr;
      normal_equations(x, jtj, jtr);
      Mat3d damped = jtj;
      for (int k = 0; k < 3; ++k) damped[k][k] += lambda * (jtj[k][k] + 1e-12);
      const Vec3d step = solve3(damped, {-jtr[0], -jtr[1], -jtr[2]});
      const Vec3d candidate{x[0] + step[0], x[1] + step[1], x[2] + step[2]};
      const double candidate_energy = sum_squares(candidate);
      if (candidate_energy < energy) {
        // From an infinite energy (a vertex behind the camera) any finite step is progress,
        // not convergence.
        const bool converged =
            std::isfinite(energy) &&
            (energy - candidate_energy <= 1e-14 * energy || std::sqrt(dot3(step, step)) < 1e-10);
        x = candidate;
        energy = candidate_energy;
        lambda = std::max(lambda * 0.3, 1e-9);
        if (converged) break;
      } else {
        lambda *= 10.0;
        if (lambda > 1e12) break;
      }
    }
    return x;
  }
};

}  // namespace

double human_fit_energy(const HumanFrame& human, double scale, const Vec3d& x, double fx,
                        double fy, double cx, double cy, double normalize) {
  const FrameFit fit{human, scale, fx, fy, cx, cy};
  return normalize * fit.sum_squares(x) / (2.0 * double(human.mesh_vertices.size()));
}

std::optional<Vec3d> body_facing_normal(const std::vector<std::array<float, 3>>& joints,
                                        const BodyJoints& b) {
  return oriented_normal(joints, b.right_shoulder, b.left_hip, b.left_shoulder, b.right_hip,
                         b.right_wrist, b.right_shoulder);
}

std::optional<Vec3d> body_ground_normal(const std::vector<std::array<float, 3>>& joints,
                                        const BodyJoints& b, GroundMode mode) {
  if (mode == GroundMode::Heels) {
    return oriented_normal(joints, b.right_big_toe, b.left_heel, b.left_big_toe, b.right_heel,
                           b.left_knee, b.left_ankle);
  }
  return oriented_normal(joints, b.right_big_toe, b.left_ankle, b.left_big_toe, b.right_ankle,
                         b.left_knee, b.left_ankle);
}

HumanTrack fit_human(const Video& video, double fx, double fy, GroundMode ground) {
  const std::size_t frames = video.frame_count();
  HumanTrack track;
  track.scale = video.body.scale_to_cm();
  track.translation_cm.assign(frames, std::nullopt);
  track.palm_cm[0].assign(frames, std::nullopt);
  track.palm_cm[1].assign(frames, std::nullopt);
  track.facing.assign(frames, std::nullopt);
  track.ground.assign(frames, std::nullopt);
  track.fit_error.assign(frames, 0.0);
  const double cx = 0.5 * video.width, cy = 0.5 * video.height;
  const double normalize = 1.0 / (0.5 * (video.width + video.height));
  for (std::size_t t = 0; t < frames; ++t) {
    if (!video.humans[t]) continue;
    const HumanFrame& human = *video.humans[t];
    if (human.mesh_vertices.empty() || human.mesh_vertices.size() != human.vertices_2d.size()) {
      throw bad_input(video.frames[t].mesh.string() +
                      ": the body mesh and its 2D vertices differ in count");
    }
    const FrameFit fit{human, track.scale, fx, fy, cx, cy};
    const Vec3d x = fit.solve();
    const double energy = human_fit_energy(human, track.scale, x, fx, fy, cx, cy, normalize);
    if (!std::isfinite(energy)) {
      throw bad_input(video.frames[t].vertices_2d.string() +
                      ": the body cannot be placed in front of the camera");
    }
    track.translation_cm[t] = x;
    track.fit_error[t] = energy;
    const uint32_t palms[2] = {video.body.left_palm, video.body.right_palm};
    for (int hand = 0; hand < 2; ++hand) {
      const auto& m = human.mesh_vertices.at(palms[hand]);
      track.palm_cm[hand][t] = Vec3d{track.scale * m[0] + x[0], track.scale * m[1] + x[1],
                                     track.scale * m[2] + x[2]};
    }
    track.facing[t] = body_facing_normal(human.joints, video.body.joints);
    track.ground[t] = body_ground_normal(human.joints, video.body.joints, ground);
  }
  return track;
}

}  // namespace hoifit
