// The differentiable pose: the 6D rotation (PyTorch3D's row convention), hand-computed
// poses of a door and a drawer, and the analytic Jacobians and vector-Jacobian product
// against central finite differences in double.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <sstream>
#include <vector>

#include "hoifit/error.hpp"
#include "hoifit/model.hpp"
#include "hoifit/pose.hpp"

using hoifit::ArticulatedModel;
using hoifit::Joint;
using hoifit::JointType;
using hoifit::Mat3d;
using hoifit::ObjectPose;
using hoifit::Vec3d;

namespace {

constexpr double kPi = std::numbers::pi;

// A tetrahedron with its first corner at `at` (so different parts never share positions).
void append_tetrahedron(ArticulatedModel& model, std::array<float, 3> at,
                        const std::optional<Joint>& joint) {
  std::vector<std::array<float, 3>> positions = {
      at,
      {at[0] + 0.2f, at[1], at[2]},
      {at[0], at[1] + 0.3f, at[2]},
      {at[0], at[1], at[2] + 0.25f},
  };
  hoifit::append_part(model, "part" + std::to_string(model.parts.size()), positions,
                      {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 3}}, joint);
}

// A door (revolute, hinge along an oblique axis), a drawer (prismatic) and a base.
ArticulatedModel door_drawer_base() {
  ArticulatedModel model;
  Joint door;
  door.type = JointType::Revolute;
  door.origin = {0.4, -0.1, 0.3};
  const double n = std::sqrt(0.1 * 0.1 + 1.0 + 0.2 * 0.2);
  door.axis = {0.1 / n, 1.0 / n, -0.2 / n};
  door.upper = kPi / 2;
  Joint drawer;
  drawer.type = JointType::Prismatic;
  drawer.origin = {0, 0, 0};
  drawer.axis = {0, 0, 1};
  drawer.upper = 0.4;
  append_tetrahedron(model, {-0.3f, 0.1f, 0.2f}, door);
  append_tetrahedron(model, {0.1f, -0.4f, 0.1f}, drawer);
  append_tetrahedron(model, {-0.2f, -0.2f, -0.3f}, std::nullopt);
  hoifit::validate_model(model, "test");
  return model;
}

// A pose with nothing special: r6 neither orthonormal nor unit, non-uniform scale.
ObjectPose generic_pose() {
  ObjectPose pose;
  pose.r6 = {0.9, 0.2, -0.3, -0.1, 1.2, 0.4};
  pose.x = {12.0, -30.0, 240.0};
  pose.s = {60.0, 45.0, 80.0};
  pose.theta = {0.7, 23.0};
  return pose;
}

double norm(const Vec3d& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }
Vec3d diff(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }

// |fd - analytic| relative to |analytic|; an analytic zero must be matched within 1e-12.
double relative_error(const Vec3d& fd, const Vec3d& analytic) {
  return norm(diff(fd, analytic)) / std::max(norm(analytic), 1e-6);
}

Mat3d multiply(const Mat3d& a, const Mat3d& b) {
  Mat3d m{};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) m[r][c] += a[r][k] * b[k][c];
  return m;
}

double determinant(const Mat3d& m) {
  return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
         m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
         m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

void expect_near(const Vec3d& actual, const Vec3d& expected, double tolerance) {
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(actual[i], expected[i], tolerance) << "component " << i;
}

}  // namespace

TEST(PoseRotation, SixDIsTheFirstTwoRows) {
  // b1 = (0, 1, 0), b2 = (-1, 0, 0) are rows, so R e_x (the first column) is (0, -1, 0);
  // a column convention would give b1 = (0, 1, 0) instead.
  const Mat3d r = hoifit::rotation_from_6d({0, 1, 0, -1, 0, 0});
  const Mat3d expected = {{{0, 1, 0}, {-1, 0, 0}, {0, 0, 1}}};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_DOUBLE_EQ(r[i][j], expected[i][j]) << i << "," << j;
  EXPECT_EQ(hoifit::rotation_6d_from_matrix(r), (std::array<double, 6>{0, 1, 0, -1, 0, 0}));
}

TEST(PoseRotation, GramSchmidtGivesARotation) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 50; ++trial) {
    std::array<double, 6> r6;
    for (double& v : r6) v = normal(rng);
    const Mat3d r = hoifit::rotation_from_6d(r6);
    const Mat3d rt = {
        {{r[0][0], r[1][0], r[2][0]}, {r[0][1], r[1][1], r[2][1]}, {r[0][2], r[1][2], r[2][2]}}};
    const Mat3d identity = multiply(r, rt);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) EXPECT_NEAR(identity[i][j], i == j ? 1.0 : 0.0, 1e-12);
    EXPECT_NEAR(determinant(r), 1.0, 1e-12);
    // The first row is a1's direction, and the round trip through 6D keeps R.
    const double n1 = std::sqrt(r6[0] * r6[0] + r6[1] * r6[1] + r6[2] * r6[2]);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(r[0][j], r6[j] / n1, 1e-12);
    const Mat3d again = hoifit::rotation_from_6d(hoifit::rotation_6d_from_matrix(r));
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) EXPECT_NEAR(again[i][j], r[i][j], 1e-12);
  }
}

TEST(PoseRotation, AboutAxisIsRightHanded) {
  const Mat3d q = hoifit::rotation_about_axis({0, 0, 1}, kPi / 2);
  const Vec3d x_turned = {q[0][0], q[1][0], q[2][0]};  // Q e_x
  expect_near(x_turned, {0, 1, 0}, 1e-15);
  // Against the quaternion form for an oblique axis.
  const Vec3d a = {2.0 / 7, 3.0 / 7, 6.0 / 7};
  const double angle = 1.1;
  const double w = std::cos(angle / 2), x = a[0] * std::sin(angle / 2),
               y = a[1] * std::sin(angle / 2), z = a[2] * std::sin(angle / 2);
  const Mat3d from_quaternion = {
      {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
       {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
       {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
  const Mat3d r = hoifit::rotation_about_axis(a, angle);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(r[i][j], from_quaternion[i][j], 1e-15);
}

TEST(PoseRotation, SixDVjpMatchesFiniteDifferences) {
  const std::array<double, 6> r6 = {0.9, 0.2, -0.3, -0.1, 1.2, 0.4};
  const Mat3d weights = {{{0.3, -1.2, 0.5}, {2.0, 0.1, -0.7}, {-0.4, 0.9, 1.5}}};
  const auto energy = [&](const std::array<double, 6>& p) {
    const Mat3d r = hoifit::rotation_from_6d(p);
    double e = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) e += weights[i][j] * r[i][j];
    return e;
  };
  const std::array<double, 6> grad = hoifit::rotation_6d_vjp(r6, weights);
  for (int j = 0; j < 6; ++j) {
    const double h = 1e-6;
    std::array<double, 6> plus = r6, minus = r6;
    plus[j] += h;
    minus[j] -= h;
    const double fd = (energy(plus) - energy(minus)) / (2 * h);
    EXPECT_NEAR(fd, grad[j], 1e-6 * std::max(1.0, std::abs(grad[j]))) << "r6[" << j << "]";
  }
}

TEST(PoseKnownAnswer, DoorOpensNinetyDegreesTowardsTheViewer) {
  // A door in the CAD frame: hinge on its right edge at (0.5, 0, 0.5), axis up (+y); its
  // left front corner (-0.5, 0, 0.5). Flipped: corner (-0.5, 0, -0.5), hinge origin
  // (0.5, 0, -0.5), axis (0, -1, 0). Scaled by s = (100, 50, 80): corner (-50, 0, -40),
  // origin (50, 0, -40), so the corner is (-100, 0, 0) from the hinge; turning that by
  // +90 degrees about (0, -1, 0) gives (0, 0, -100) (a x v = (0, 0, -100)), i.e. corner
  // (50, 0, -140), and with R = I, x = (0, 0, 250): (50, 0, 110). The door swings 100 cm
  // towards the camera (the CAD front, +z, faces the camera at R = I).
  ArticulatedModel model;
  Joint hinge;
  hinge.origin = {0.5, 0, 0.5};
  hinge.axis = {0, 1, 0};
  hinge.upper = kPi / 2;
  hoifit::append_part(model, "door", {{-0.5f, 0.0f, 0.5f}, {0.5f, 0.0f, 0.5f}, {0.5f, 0.5f, 0.5f}},
                      {{0, 1, 2}}, hinge);
  hoifit::append_part(model, "base", {{-0.5f, 0, -0.5f}, {0.5f, 0, -0.5f}, {0, 1, -0.5f}},
                      {{0, 1, 2}}, std::nullopt);
  ObjectPose pose;
  pose.x = {0, 0, 250};
  pose.s = {100, 50, 80};
  pose.theta = {kPi / 2};
  expect_near(hoifit::pose_vertex(model, pose, 0), {50, 0, 110}, 1e-12);
  // The hinge line does not move; a vertex above it only gets flipped and scaled.
  expect_near(hoifit::pose_vertex(model, pose, 1), {50, 0, 210}, 1e-12);
  expect_near(hoifit::pose_vertex(model, pose, 2), {50, -25, 210}, 1e-12);
  // The base ignores theta: (0.5, 0, -0.5) -> flipped (0.5, 0, 0.5) -> (50, 0, 40) + x.
  expect_near(hoifit::pose_vertex(model, pose, 4), {50, 0, 290}, 1e-12);

  // Now with a global rotation R = rows (0,1,0), (-1,0,0), (0,0,1): (x, y, z) -> (y, -x, z).
  pose.r6 = {0, 1, 0, -1, 0, 0};
  expect_near(hoifit::pose_vertex(model, pose, 0), {0, -50, 110}, 1e-12);
  // The float front gives the same numbers.
  const std::vector<float> posed = hoifit::pose_vertices(model, pose);
  ASSERT_EQ(posed.size(), 3 * model.vertices.size());
  EXPECT_FLOAT_EQ(posed[0], 0.0f);
  EXPECT_FLOAT_EQ(posed[1], -50.0f);
  EXPECT_FLOAT_EQ(posed[2], 110.0f);
}

TEST(PoseKnownAnswer, DrawerSlidesAlongItsAxisInCentimetres) {
  // Axis +z (CAD front) -> (0, 0, -1) flipped; theta = 30 moves 30 cm whatever the scale.
  ArticulatedModel model;
  Joint slide;
  slide.type = JointType::Prismatic;
  slide.axis = {0, 0, 1};
  slide.upper = 0.5;
  hoifit::append_part(model, "drawer", {{0, 0, 0.5f}, {0.25f, 0, 0.5f}, {0, 0.125f, 0.5f}},
                      {{0, 1, 2}}, slide);
  hoifit::append_part(model, "base", {{0, 0, -0.5f}, {0.25f, 0, -0.5f}, {0, 0.125f, -0.5f}},
                      {{0, 1, 2}}, std::nullopt);
  ObjectPose pose;
  pose.x = {1, 2, 200};
  pose.s = {40, 40, 60};
  pose.theta = {30};
  // (0.25, 0, 0.5) -> flipped (0.25, 0, -0.5) -> scaled (10, 0, -30) -> slid (10, 0, -60).
  expect_near(hoifit::pose_vertex(model, pose, 1), {11, 2, 140}, 1e-12);
}

TEST(PoseJacobian, MatchesFiniteDifferences) {
  const ArticulatedModel model = door_drawer_base();
  const ObjectPose pose = generic_pose();
  const std::vector<double> packed = hoifit::pack_pose(pose);
  ASSERT_EQ(packed.size(), hoifit::kPoseGlobalParameters + 2);
  const char* names[] = {"r6[0]", "r6[1]", "r6[2]", "r6[3]", "r6[4]", "r6[5]",    "x[0]",
                         "x[1]",  "x[2]",  "s[0]",  "s[1]",  "s[2]",  "theta[0]", "theta[1]"};
  double worst = 0;
  for (uint32_t v = 0; v < model.vertices.size(); ++v) {
    const std::vector<Vec3d> jacobian = hoifit::pose_vertex_jacobian(model, pose, v);
    ASSERT_EQ(jacobian.size(), packed.size());
    for (std::size_t j = 0; j < packed.size(); ++j) {
      const double h = 1e-5 * std::max(1.0, std::abs(packed[j]));
      std::vector<double> plus = packed, minus = packed;
      plus[j] += h;
      minus[j] -= h;
      const Vec3d vp = hoifit::pose_vertex(model, hoifit::unpack_pose(plus), v);
      const Vec3d vm = hoifit::pose_vertex(model, hoifit::unpack_pose(minus), v);
      const Vec3d fd = {(vp[0] - vm[0]) / (2 * h), (vp[1] - vm[1]) / (2 * h),
                        (vp[2] - vm[2]) / (2 * h)};
      const double error = relative_error(fd, jacobian[j]);
      worst = std::max(worst, error);
      EXPECT_LT(error, 1e-6) << "vertex " << v << ", d/d" << names[j];
    }
  }
  std::ostringstream worst_text;
  worst_text << std::scientific << worst;
  RecordProperty("worst_relative_error", worst_text.str());
  // theta of a part moves only that part: the door's column is zero on the drawer.
  EXPECT_EQ(hoifit::pose_vertex_jacobian(model, pose, 4)[12], (Vec3d{0, 0, 0}));
}

TEST(PoseJacobian, VjpMatchesJacobianAndFiniteDifferences) {
  const ArticulatedModel model = door_drawer_base();
  const ObjectPose pose = generic_pose();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  std::vector<float> grad_vertices(3 * model.vertices.size());
  for (float& g : grad_vertices) g = uniform(rng);

  const ObjectPose grad = hoifit::pose_vjp(model, pose, grad_vertices);
  const std::vector<double> vjp = hoifit::pack_pose(grad);

  // Sum over vertices of J^T g.
  std::vector<double> expected(vjp.size(), 0.0);
  for (uint32_t v = 0; v < model.vertices.size(); ++v) {
    const std::vector<Vec3d> jacobian = hoifit::pose_vertex_jacobian(model, pose, v);
    for (std::size_t j = 0; j < expected.size(); ++j) {
      for (int i = 0; i < 3; ++i) expected[j] += jacobian[j][i] * grad_vertices[3 * v + i];
    }
  }
  // E = sum g · V, differentiated numerically.
  const std::vector<double> packed = hoifit::pack_pose(pose);
  const auto energy = [&](const std::vector<double>& values) {
    const ObjectPose p = hoifit::unpack_pose(values);
    double e = 0;
    for (uint32_t v = 0; v < model.vertices.size(); ++v) {
      const Vec3d posed = hoifit::pose_vertex(model, p, v);
      for (int i = 0; i < 3; ++i) e += grad_vertices[3 * v + i] * posed[i];
    }
    return e;
  };
  for (std::size_t j = 0; j < vjp.size(); ++j) {
    const double scale = std::max(std::abs(expected[j]), 1e-6);
    EXPECT_LT(std::abs(vjp[j] - expected[j]) / scale, 1e-12) << "parameter " << j;
    const double h = 1e-5 * std::max(1.0, std::abs(packed[j]));
    std::vector<double> plus = packed, minus = packed;
    plus[j] += h;
    minus[j] -= h;
    const double fd = (energy(plus) - energy(minus)) / (2 * h);
    EXPECT_LT(std::abs(fd - vjp[j]) / scale, 1e-6) << "parameter " << j;
  }
}

TEST(PoseVertices, FloatFrontMatchesDoublePose) {
  const ArticulatedModel model = door_drawer_base();
  const ObjectPose pose = generic_pose();
  std::vector<float> out(3 * model.vertices.size() + 6, -1.0f);
  // Written into a sub-range of a larger batch array, as the renderer's input is laid out.
  hoifit::pose_vertices(model, pose, std::span<float>(out).subspan(3, 3 * model.vertices.size()));
  EXPECT_EQ(out[0], -1.0f);
  EXPECT_EQ(out.back(), -1.0f);
  for (uint32_t v = 0; v < model.vertices.size(); ++v) {
    const Vec3d expected = hoifit::pose_vertex(model, pose, v);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(out[3 + 3 * v + i], static_cast<float>(expected[i]));
  }
}

TEST(PoseVertices, PackUnpackRoundTrip) {
  const ObjectPose pose = generic_pose();
  const ObjectPose back = hoifit::unpack_pose(hoifit::pack_pose(pose));
  EXPECT_EQ(back.r6, pose.r6);
  EXPECT_EQ(back.x, pose.x);
  EXPECT_EQ(back.s, pose.s);
  EXPECT_EQ(back.theta, pose.theta);
}

TEST(PoseVertices, WrongSizesAreInternalErrors) {
  const ArticulatedModel model = door_drawer_base();
  ObjectPose pose = generic_pose();
  std::vector<float> out(3 * model.vertices.size());
  const auto kind_of = [](auto&& f) {
    try {
      f();
    } catch (const hoifit::Error& e) {
      return e.kind();
    }
    return hoifit::ErrorKind::BadInput;  // "did not throw" fails the comparison below
  };
  EXPECT_EQ(kind_of([&] { hoifit::pose_vertices(model, pose, std::span<float>(out).first(3)); }),
            hoifit::ErrorKind::Internal);
  EXPECT_EQ(kind_of([&] { hoifit::pose_vjp(model, pose, std::span<const float>(out).first(6)); }),
            hoifit::ErrorKind::Internal);
  EXPECT_EQ(kind_of([&] { hoifit::pose_vertex(model, pose, 1000); }), hoifit::ErrorKind::Internal);
  pose.theta.pop_back();
  EXPECT_EQ(kind_of([&] { hoifit::pose_vertices(model, pose, out); }), hoifit::ErrorKind::Internal);
  EXPECT_EQ(kind_of([&] { hoifit::unpack_pose(std::vector<double>(11)); }),
            hoifit::ErrorKind::Internal);
}
