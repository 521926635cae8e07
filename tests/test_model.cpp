// The articulated model: welding, assembly with append_part, bounding boxes, and
// validate_model / validate_mesh refusing every kind of degenerate model with a message
// that names the part and the problem.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "hoifit/error.hpp"
#include "hoifit/model.hpp"
#include "test_util.hpp"

using hoifit::ArticulatedModel;
using hoifit::Joint;
using hoifit::JointType;
using Positions = std::vector<std::array<float, 3>>;
using Triangles = std::vector<std::array<uint32_t, 3>>;

namespace {

using hoifit::test::throws_bad_input_with;

Joint door_joint() {
  Joint joint;
  joint.origin = {0.5, 0, 0.5};
  joint.axis = {0, 1, 0};
  joint.upper = 1.5;
  return joint;
}

// A door (a quad, 4 vertices) and a base (a triangle), valid.
ArticulatedModel door_and_base() {
  ArticulatedModel model;
  model.category = "refrigerator";
  model.id = "10000";
  hoifit::append_part(
      model, "0_rescaled_sapien",
      {{-0.5f, -0.5f, 0.5f}, {0.5f, -0.5f, 0.5f}, {0.5f, 0.5f, 0.5f}, {-0.5f, 0.5f, 0.5f}},
      {{0, 1, 2}, {0, 2, 3}}, door_joint());
  hoifit::append_part(model, "1_rescaled_sapien",
                      {{-0.5f, -0.5f, -0.5f}, {0.5f, -0.5f, -0.5f}, {0.0f, 0.5f, -0.5f}},
                      {{0, 1, 2}}, std::nullopt);
  model.parts[0].contacts = {0, 3};
  return model;
}

}  // namespace

TEST(ModelWeld, MergesEqualPositionsKeepingFirstOccurrences) {
  Positions positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}, {-0.0f, 1, 0}, {5, 5, 5}};
  Triangles triangles = {{0, 1, 2}, {3, 4, 0}};
  const std::vector<uint32_t> remap = hoifit::weld_vertices(positions, triangles);
  // -0 and +0 are the same coordinate; the unused vertex (5, 5, 5) is kept.
  EXPECT_EQ(remap, (std::vector<uint32_t>{0, 1, 2, 1, 2, 3}));
  EXPECT_EQ(positions, (Positions{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 5, 5}}));
  EXPECT_EQ(triangles, (Triangles{{0, 1, 2}, {1, 2, 0}}));
}

TEST(ModelAppendPart, BuildsContiguousWeldedParts) {
  ArticulatedModel model;
  // The door's quad as two separate triangles (6 corners, 4 positions).
  const std::vector<uint32_t> door = hoifit::append_part(
      model, "door", {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 0, 0}, {1, 1, 0}, {0, 1, 0}},
      {{0, 1, 2}, {3, 4, 5}}, door_joint());
  // The base repeats a door position: parts are never welded together.
  const std::vector<uint32_t> base = hoifit::append_part(
      model, "base", {{0, 0, 0}, {1, 0, -1}, {0, 1, -1}}, {{0, 1, 2}}, std::nullopt);
  EXPECT_EQ(door, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
  EXPECT_EQ(base, (std::vector<uint32_t>{4, 5, 6}));
  ASSERT_EQ(model.parts.size(), 2u);
  EXPECT_EQ(model.movable_count(), 1u);
  EXPECT_EQ(model.parts[0].joint, 0);
  EXPECT_EQ(model.base().joint, -1);
  EXPECT_EQ(model.parts[0].vertex_end, 4u);
  EXPECT_EQ(model.parts[1].vertex_begin, 4u);
  EXPECT_EQ(model.parts[1].triangle_begin, 2u);
  EXPECT_EQ(model.triangles[2], (std::array<uint32_t, 3>{4, 5, 6}));
  EXPECT_NO_THROW(hoifit::validate_model(model, "m"));
}

TEST(ModelBoundingBox, WholeModelAndOnePart) {
  const ArticulatedModel model = door_and_base();
  const hoifit::Aabb all = hoifit::bounding_box(model);
  EXPECT_EQ(all.min, (std::array<float, 3>{-0.5f, -0.5f, -0.5f}));
  EXPECT_EQ(all.max, (std::array<float, 3>{0.5f, 0.5f, 0.5f}));
  const hoifit::Aabb base = hoifit::bounding_box(model, model.base());
  EXPECT_EQ(base.min, (std::array<float, 3>{-0.5f, -0.5f, -0.5f}));
  EXPECT_EQ(base.max, (std::array<float, 3>{0.5f, 0.5f, -0.5f}));
}

TEST(ModelValidate, AcceptsAValidModel) {
  EXPECT_NO_THROW(hoifit::validate_model(door_and_base(), "m"));
}

TEST(ModelValidate, RefusesDegenerateModels) {
  struct Case {
    const char* what;
    void (*breaks)(ArticulatedModel&);
    std::vector<std::string_view> message;
  };
  const Case cases[] = {
      {"no parts", [](ArticulatedModel& m) { m = ArticulatedModel{}; }, {"m: model has no parts"}},
      {"joint count",
       [](ArticulatedModel& m) { m.joints.push_back(door_joint()); },
       {"m: 2 parts but 2 joints"}},
      {"nan vertex",
       [](ArticulatedModel& m) { m.vertices[2][1] = std::numeric_limits<float>::quiet_NaN(); },
       {"m: part 0 (\"0_rescaled_sapien\"): vertex 2 has a non-finite coordinate"}},
      {"zero-area triangle",
       [](ArticulatedModel& m) {
         m.vertices[2] = {0.0f, -0.5f, 0.5f};
       },  // between 0 and 1
       {"triangle 0 (0-based vertices 0, 1, 2) has zero area"}},
      {"triangle across parts",
       [](ArticulatedModel& m) { m.triangles[1][2] = 5; },
       {"part 0", "triangle 1 uses vertex 5, but the part has vertices 0 to 3"}},
      {"part without vertices",
       [](ArticulatedModel& m) {
         m.vertices.erase(m.vertices.begin() + 4, m.vertices.end());
         m.triangles.pop_back();
         m.parts[1].vertex_end = 4;
         m.parts[1].triangle_end = 2;
       },
       {"part 1 (\"1_rescaled_sapien\"): no vertices"}},
      {"not welded",
       [](ArticulatedModel& m) {
         m.vertices.push_back(m.vertices[4]);
         m.parts[1].vertex_end = 8;
       },
       {"part 1", "vertices 4 and 7 have the same coordinates (not welded)"}},
      {"base with a joint",
       [](ArticulatedModel& m) { m.parts[1].joint = 0; },
       {"part 1", "has joint 0, expected -1"}},
      {"gap between parts",
       [](ArticulatedModel& m) { m.parts[1].vertex_begin = 5; },
       {"part 1", "range does not follow the previous part"}},
      {"uncovered vertices",
       [](ArticulatedModel& m) {
         m.vertices.push_back({9, 9, 9});
       },
       {"the parts do not cover all 8 vertices"}},
      {"axis not unit",
       [](ArticulatedModel& m) {
         m.joints[0].axis = {0, 2, 0};
       },
       {"part 0", "joint axis has length 2"}},
      {"limits reversed",
       [](ArticulatedModel& m) {
         m.joints[0].lower = 1;
         m.joints[0].upper = 0.5;
       },
       {"part 0", "joint limits reversed (lower 1 > upper 0.5)"}},
      {"infinite origin",
       [](ArticulatedModel& m) { m.joints[0].origin[0] = std::numeric_limits<double>::infinity(); },
       {"part 0", "joint origin or axis is not finite"}},
      {"contact out of range",
       [](ArticulatedModel& m) { m.parts[0].contacts.push_back(7); },
       {"part 0", "contact vertex 7 out of range (7 vertices)"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    ArticulatedModel model = door_and_base();
    c.breaks(model);
    EXPECT_TRUE(throws_bad_input_with([&] { hoifit::validate_model(model, "m"); }, c.message));
  }
}

TEST(ModelValidate, MeshChecks) {
  const Positions square = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  EXPECT_NO_THROW(hoifit::validate_mesh(square, Triangles{{0, 1, 2}, {0, 2, 3}}, "sq.obj"));
  EXPECT_TRUE(throws_bad_input_with([&] { hoifit::validate_mesh({}, Triangles{}, "e.obj"); },
                                    {"e.obj: no vertices"}));
  EXPECT_TRUE(throws_bad_input_with([&] { hoifit::validate_mesh(square, Triangles{}, "sq.obj"); },
                                    {"sq.obj: no triangles"}));
  EXPECT_TRUE(throws_bad_input_with(
      [&] {
        hoifit::validate_mesh(square, Triangles{{0, 1, 4}}, "sq.obj");
      },
      {"sq.obj: triangle 0 uses vertex 4, but there are 4 vertices"}));
  // Collinear corners and a repeated corner have zero area; a thin sliver does not.
  const Positions line = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {2, 2, 2.0001f}};
  EXPECT_TRUE(throws_bad_input_with(
      [&] {
        hoifit::validate_mesh(line, Triangles{{0, 1, 2}}, "l.obj");
      },
      {"l.obj: triangle 0 (0-based vertices 0, 1, 2) has zero area"}));
  EXPECT_TRUE(throws_bad_input_with(
      [&] {
        hoifit::validate_mesh(line, Triangles{{0, 3, 3}}, "l.obj");
      },
      {"has zero area"}));
  EXPECT_NO_THROW(hoifit::validate_mesh(line, Triangles{{0, 1, 3}}, "l.obj"));
}
