// The PartNet-Mobility importer: a small raw model built here (a body, a door on a rotated
// hinge frame with a knob, a drawer on a rotated slider frame, a button and a tiny door
// that must fold into the base) checked against hand-computed canonical positions; the
// SAPIEN-world orientation; simplification of a dense model (silhouette IoU from 8 views
// and the triangle count); contacts; broken inputs, each a one-line Error naming the file;
// and the command line, read back with read_cad_model.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hoifit/cad.hpp"
#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/model.hpp"
#include "hoifit/obj.hpp"
#include "hoifit/partnet.hpp"
#include "hoifit/primitives.hpp"
#include "hoifit/raster.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using hoifit::ArticulatedModel;
using hoifit::PartnetImportOptions;
using Vec3 = std::array<double, 3>;

namespace {

using hoifit::test::message_has;
using hoifit::test::throws_with;
using hoifit::test::write_text;
using TempDir = hoifit::test::TaggedTempDir<"hoifit_partnet">;  // /tmp/hoifit_partnet_XXXXXX

constexpr double kPi = std::numbers::pi;

// A centred box of the given size, each face split into n x n quads.
void write_box(const fs::path& path, double sx, double sy, double sz, uint32_t n) {
  const hoifit::SimpleMesh box = hoifit::make_box(float(sx), float(sy), float(sz), n);
  fs::create_directories(path.parent_path());
  hoifit::write_obj(path, {box.vertices, box.triangles});
}

std::string replaced(std::string text, std::string_view from, std::string_view to) {
  const size_t at = text.find(from);
  if (at == std::string::npos)
    throw std::runtime_error("test bug: '" + std::string(from) + "' not found");
  return text.replace(at, from.size(), to);
}

// The test cabinet, in its body frame (link_2; the root joint turns it into SAPIEN's world
// exactly as real models do, so the canonical frame equals this frame before centring and
// scaling):
//   body    x [-1, 1], y [-1, 1], z [-0.5, 0.5]                      link_2, fixed
//   door    x [-1, 1], y [0, 1], z [0.5, 0.6], hinge x = 1, z = 0.5,  link_0, revolute
//           axis +y, [0, pi/2]; its joint frame is yawed by 90 degrees (joint x = body y)
//   knob    x [-0.9, -0.8], y [0.4, 0.6], z [0.55, 0.6] on the door,  link_3, continuous
//   drawer  x [-1, 1], y [-1, 0], z [-0.4, 0.6], opens along +z by     link_1, prismatic
//           [0, 0.8]; its joint frame is rolled by 90 degrees (joint y = body z) and its
//           visual yawed by 90 degrees; origin (0, -0.5, 0)
//   button  x [0.8, 0.9], y [-0.9, -0.8], z [0.45, 0.5]                link_4, prismatic
//   tiny    a 0.02 cube at the centre labelled rotation_door           link_5, revolute
// Bounding box x [-1, 1], y [-1, 1], z [-0.5, 0.6]: centre (0, 0, 0.05), largest extent 2,
// so canonical = (body - (0, 0, 0.05)) / 2.
const char* kCabinetUrdf = R"(<?xml version="1.0" ?>
<robot name="partnet_test_cabinet">
	<link name="base"/>
	<link name="link_0">
		<visual name="door-1">
			<origin xyz="0.5 1 0.05"/>
			<geometry>
				<mesh filename="textured_objs/original-1.obj"/>
			</geometry>
		</visual>
	</link>
	<link name="link_1">
		<visual name="drawer-2">
			<origin xyz="0 0.1 0" rpy="0 0 1.5707963267948966"/>
			<geometry>
				<mesh filename="textured_objs/original-2.obj"/>
			</geometry>
		</visual>
	</link>
	<link name="link_2">
		<visual name="body-3">
			<origin xyz="0 0 0"/>
			<geometry>
				<mesh filename="textured_objs/original-3.obj"/>
			</geometry>
		</visual>
	</link>
	<link name="link_3">
		<visual name="knob-4">
			<geometry>
				<mesh filename="textured_objs/original-4.obj"/>
			</geometry>
		</visual>
	</link>
	<link name="link_4">
		<visual name="button-5">
			<origin xyz="0.85 -0.85 0.475"/>
			<geometry>
				<mesh filename="textured_objs/original-5.obj"/>
			</geometry>
		</visual>
	</link>
	<link name="link_5">
		<visual name="tiny-6">
			<geometry>
				<mesh filename="textured_objs/original-6.obj"/>
			</geometry>
		</visual>
	</link>
	<joint name="joint_0" type="revolute">
		<origin xyz="1 0 0.5" rpy="0 0 1.5707963267948966"/>
		<axis xyz="1 0 0"/>
		<child link="link_0"/>
		<parent link="link_2"/>
		<limit lower="0" upper="1.5707963267948966"/>
	</joint>
	<joint name="joint_1" type="prismatic">
		<origin xyz="0 -0.5 0" rpy="1.5707963267948966 0 0"/>
		<axis xyz="0 1 0"/>
		<child link="link_1"/>
		<parent link="link_2"/>
		<limit lower="0" upper="0.8"/>
	</joint>
	<joint name="joint_2" type="fixed">
		<origin rpy="1.570796326794897 0 -1.570796326794897" xyz="0 0 0"/>
		<child link="link_2"/>
		<parent link="base"/>
	</joint>
	<joint name="joint_3" type="continuous">
		<origin xyz="0.5 1.85 0.075"/>
		<axis xyz="0 0 1"/>
		<child link="link_3"/>
		<parent link="link_0"/>
	</joint>
	<joint name="joint_4" type="prismatic">
		<origin xyz="0 0 0"/>
		<axis xyz="0 0 1"/>
		<child link="link_4"/>
		<parent link="link_2"/>
		<limit lower="0" upper="0.01"/>
	</joint>
	<joint name="joint_5" type="revolute">
		<axis xyz="0 1 0"/>
		<child link="link_5"/>
		<parent link="link_2"/>
		<limit lower="0" upper="1"/>
	</joint>
</robot>
)";

const char* kCabinetSemantics =
    "link_0 hinge door\n"
    "link_1 slider drawer\n"
    "link_2 heavy cabinet_body\n"
    "link_3 hinge knob\n"
    "link_4 slider button\n"
    "link_5 hinge rotation_door\n";

// The annotation as the release writes it (jointData left empty: the importer takes the
// joints from the URDF and only the names from here).
const char* kCabinetMobility = R"([
  {"id": 0, "parent": 2, "joint": "hinge", "name": "door",
   "parts": [{"id": 1, "name": "door", "children": []}], "jointData": {}},
  {"id": 1, "parent": 2, "joint": "slider", "name": "drawer",
   "parts": [{"id": 2, "name": "drawer", "children": []}], "jointData": {}},
  {"id": 2, "parent": -1, "joint": "heavy", "name": "cabinet_body",
   "parts": [{"id": 3, "name": "body", "children": []}], "jointData": {}},
  {"id": 3, "parent": 0, "joint": "hinge", "name": "knob",
   "parts": [{"id": 4, "name": "knob", "children": []}], "jointData": {}},
  {"id": 4, "parent": 2, "joint": "slider", "name": "button",
   "parts": [{"id": 5, "name": "button", "children": []}], "jointData": {}},
  {"id": 5, "parent": 2, "joint": "hinge", "name": "rotation_door",
   "parts": [{"id": 6, "name": "door", "children": []}], "jointData": {}}
])";

// Writes the test cabinet into dir (any of the three text files may be given instead).
void write_cabinet(const fs::path& dir, const std::string& urdf = kCabinetUrdf,
                   const std::string& semantics = kCabinetSemantics,
                   const std::string& mobility = kCabinetMobility) {
  write_text(dir / "mobility.urdf", urdf);
  write_text(dir / "semantics.txt", semantics);
  write_text(dir / "mobility_v2.json", mobility);
  const fs::path objs = dir / "textured_objs";
  write_box(objs / "original-1.obj", 1, 2, 0.1, 1);         // door, in its link frame
  write_box(objs / "original-2.obj", 1, 2, 1, 2);           // drawer, before its visual's yaw
  write_box(objs / "original-3.obj", 2, 2, 1, 1);           // body
  write_box(objs / "original-4.obj", 0.2, 0.1, 0.05, 1);    // knob, in the door's frame
  write_box(objs / "original-5.obj", 0.1, 0.1, 0.05, 1);    // button
  write_box(objs / "original-6.obj", 0.02, 0.02, 0.02, 1);  // tiny door
}

PartnetImportOptions options(const std::string& category = "storage_prismatic",
                             size_t triangles = 2500) {
  PartnetImportOptions o;
  o.category = category;
  o.target_triangles = triangles;
  return o;
}

// options() whose warnings are appended to `warnings` instead of printed.
PartnetImportOptions collecting(std::vector<std::string>& warnings,
                                const std::string& category = "storage_prismatic",
                                size_t triangles = 2500) {
  PartnetImportOptions o = options(category, triangles);
  o.warn = [&warnings](const std::string& text) { warnings.push_back(text); };
  return o;
}

// Body frame -> canonical (see the cabinet's comment).
Vec3 canonical(const Vec3& body) { return {body[0] / 2, body[1] / 2, (body[2] - 0.05) / 2}; }

// The canonical positions of the lattice points make_box(size, n) puts on a box of that
// size centred at `centre` (body frame).
std::vector<Vec3> box_points(const Vec3& centre, const Vec3& size, uint32_t n) {
  const hoifit::SimpleMesh box =
      hoifit::make_box(float(size[0]), float(size[1]), float(size[2]), n);
  std::vector<Vec3> points;
  for (const auto& v : box.vertices)
    points.push_back(canonical({centre[0] + v[0], centre[1] + v[1], centre[2] + v[2]}));
  return points;
}

std::vector<Vec3> part_vertices(const ArticulatedModel& model, size_t part) {
  std::vector<Vec3> points;
  const hoifit::Part& p = model.parts[part];
  for (uint32_t v = p.vertex_begin; v < p.vertex_end; ++v)
    points.push_back({model.vertices[v][0], model.vertices[v][1], model.vertices[v][2]});
  return points;
}

// Every expected point matches a distinct actual point within tol, and the counts agree.
testing::AssertionResult same_points(std::vector<Vec3> actual, const std::vector<Vec3>& expected,
                                     double tol = 1e-6) {
  if (actual.size() != expected.size())
    return testing::AssertionFailure() << actual.size() << " points, expected " << expected.size();
  for (const Vec3& e : expected) {
    const auto it = std::find_if(actual.begin(), actual.end(), [&](const Vec3& a) {
      return std::abs(a[0] - e[0]) <= tol && std::abs(a[1] - e[1]) <= tol &&
             std::abs(a[2] - e[2]) <= tol;
    });
    if (it == actual.end())
      return testing::AssertionFailure()
             << "no point at (" << e[0] << ", " << e[1] << ", " << e[2] << ")";
    actual.erase(it);
  }
  return testing::AssertionSuccess();
}

void expect_vec(const std::array<double, 3>& actual, const Vec3& expected, double tol = 1e-9) {
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(actual[i], expected[i], tol) << "component " << i;
}

class PartnetImport : public testing::Test {
 protected:
  void SetUp() override {
    src_ = tmp_.path() / "10001";
    write_cabinet(src_);
  }
  TempDir tmp_;
  fs::path src_;
};

TEST_F(PartnetImport, CabinetMatchesHandComputedCanonicalPositions) {
  const ArticulatedModel m = hoifit::import_partnet(src_, options());
  EXPECT_EQ(m.id, "10001");
  EXPECT_EQ(m.category, "storage_prismatic");
  ASSERT_EQ(m.parts.size(), 3u);
  ASSERT_EQ(m.movable_count(), 2u);
  EXPECT_EQ(m.parts[0].name, "0_rescaled_sapien");
  EXPECT_EQ(m.parts[2].name, "2_rescaled_sapien");

  // Part 0: the door with its knob (the continuous joint folds into the door).
  std::vector<Vec3> door = box_points({0, 0.5, 0.55}, {2, 1, 0.1}, 1);
  const std::vector<Vec3> knob = box_points({-0.85, 0.5, 0.575}, {0.1, 0.2, 0.05}, 1);
  door.insert(door.end(), knob.begin(), knob.end());
  EXPECT_TRUE(same_points(part_vertices(m, 0), door));
  EXPECT_EQ(m.parts[0].triangle_end - m.parts[0].triangle_begin, 24u);
  // Part 1: the drawer (its visual's yaw turns the 1 x 2 x 1 mesh into 2 x 1 x 1).
  EXPECT_TRUE(same_points(part_vertices(m, 1), box_points({0, -0.5, 0.1}, {2, 1, 1}, 2)));
  EXPECT_EQ(m.parts[1].triangle_end - m.parts[1].triangle_begin, 48u);
  // The base: the body, the button and the tiny door.
  std::vector<Vec3> base = box_points({0, 0, 0}, {2, 2, 1}, 1);
  for (const auto& extra : {box_points({0.85, -0.85, 0.475}, {0.1, 0.1, 0.05}, 1),
                            box_points({0, 0, 0}, {0.02, 0.02, 0.02}, 1)})
    base.insert(base.end(), extra.begin(), extra.end());
  EXPECT_TRUE(same_points(part_vertices(m, 2), base));

  // The door: hinge line x = 1, z = 0.5 in the body, vertical, limits in radians.
  const hoifit::Joint& door_joint = m.joints[0];
  EXPECT_EQ(door_joint.type, hoifit::JointType::Revolute);
  expect_vec(door_joint.origin, canonical({1, 0, 0.5}));
  expect_vec(door_joint.axis, {0, 1, 0});
  EXPECT_NEAR(door_joint.lower, 0.0, 1e-12);
  EXPECT_NEAR(door_joint.upper, kPi / 2, 1e-12);
  // The drawer: slides along +z; prismatic limits scale with the model (1/2).
  const hoifit::Joint& drawer_joint = m.joints[1];
  EXPECT_EQ(drawer_joint.type, hoifit::JointType::Prismatic);
  expect_vec(drawer_joint.origin, canonical({0, -0.5, 0}));
  expect_vec(drawer_joint.axis, {0, 0, 1});
  EXPECT_NEAR(drawer_joint.lower, 0.0, 1e-12);
  EXPECT_NEAR(drawer_joint.upper, 0.4, 1e-12);

  // Canonical frame: centred, largest extent 1.
  const hoifit::Aabb box = hoifit::bounding_box(m);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(box.min[i] + box.max[i], 0.0, 1e-6) << i;
  EXPECT_NEAR(box.max[0] - box.min[0], 1.0, 1e-6);
  EXPECT_NEAR(box.max[1] - box.min[1], 1.0, 1e-6);
  EXPECT_NEAR(box.max[2] - box.min[2], 0.55, 1e-6);
}

TEST_F(PartnetImport, ContactsSitWhereAHandGrabs) {
  const ArticulatedModel m = hoifit::import_partnet(src_, options());
  const auto at = [&](uint32_t v) { return m.vertices[v]; };
  // Door: hinge at canonical x = 0.5; the contacts lie on the front face (z = 0.275) on the
  // far side (x <= -0.35), on the door or its knob.
  const hoifit::Part& door = m.parts[0];
  ASSERT_GE(door.contacts.size(), 3u);
  ASSERT_LE(door.contacts.size(), 6u);
  for (const uint32_t c : door.contacts) {
    ASSERT_GE(c, door.vertex_begin);
    ASSERT_LT(c, door.vertex_end);
    EXPECT_NEAR(at(c)[2], 0.275, 1e-6);
    EXPECT_LE(at(c)[0], -0.35);
  }
  // Drawer: on its front face (z = 0.275), the first one at the face's centre.
  const hoifit::Part& drawer = m.parts[1];
  ASSERT_GE(drawer.contacts.size(), 3u);
  ASSERT_LE(drawer.contacts.size(), 6u);
  for (const uint32_t c : drawer.contacts) {
    ASSERT_GE(c, drawer.vertex_begin);
    ASSERT_LT(c, drawer.vertex_end);
    EXPECT_NEAR(at(c)[2], 0.275, 1e-6);
  }
  EXPECT_NEAR(at(drawer.contacts[0])[0], 0.0, 1e-6);
  EXPECT_NEAR(at(drawer.contacts[0])[1], -0.25, 1e-6);
  // The base has none, and a second import picks the same ones.
  EXPECT_TRUE(m.base().contacts.empty());
  const ArticulatedModel again = hoifit::import_partnet(src_, options());
  EXPECT_EQ(again.parts[0].contacts, door.contacts);
  EXPECT_EQ(again.parts[1].contacts, drawer.contacts);
}

TEST_F(PartnetImport, LidContactsLieOnTheEdgeOppositeTheHinge) {
  // The door relabelled as a lid: no front-face condition, the far edge only (x = -0.5 on
  // the door or the knob's far side).
  write_text(src_ / "semantics.txt",
             replaced(kCabinetSemantics, "hinge door", "hinge rotation_lid"));
  const ArticulatedModel m = hoifit::import_partnet(src_, options());
  const hoifit::Part& lid = m.parts[0];
  ASSERT_GE(lid.contacts.size(), 3u);
  for (const uint32_t c : lid.contacts) EXPECT_LE(m.vertices[c][0], -0.35);
}

TEST_F(PartnetImport, ModelWithoutTheRootRotationIsOrientedFromSapienWorld) {
  // A body whose link is the URDF root (no rotation): SAPIEN world, z up, front -x. A door
  // on its -x side must come out in front (+z), its top (+z world) up (+y).
  const std::string urdf = R"(<robot name="r">
  <link name="link_1">
    <visual><geometry><mesh filename="textured_objs/body.obj"/></geometry></visual>
  </link>
  <link name="link_0">
    <visual>
      <origin xyz="0 -0.5 0.5"/><geometry><mesh filename="textured_objs/door.obj"/></geometry>
    </visual>
  </link>
  <joint name="joint_0" type="revolute">
    <origin xyz="-0.55 0.5 -0.5"/><axis xyz="0 0 1"/>
    <parent link="link_1"/><child link="link_0"/><limit lower="-1.57" upper="0"/>
  </joint>
</robot>)";
  const fs::path dir = tmp_.path() / "20002";
  write_text(dir / "mobility.urdf", urdf);
  write_text(dir / "semantics.txt", "link_0 hinge door\nlink_1 static body\n");
  write_text(dir / "mobility_v2.json", "[]");
  write_box(dir / "textured_objs" / "body.obj", 1, 1, 2, 1);    // x [-0.5, 0.5], z [-1, 1]
  write_box(dir / "textured_objs" / "door.obj", 0.1, 1, 1, 1);  // x [-0.6, -0.5], z [-0.5, 0.5]
  const ArticulatedModel m = hoifit::import_partnet(dir, options());
  // World box x [-0.6, 0.5], y [-0.5, 0.5], z [-1, 1] -> canonical (-y, z, -x):
  // x [-0.5, 0.5], y [-1, 1], z [-0.5, 0.6]; centre (0, 0, 0.05), scale 1/2.
  const hoifit::Aabb door = hoifit::bounding_box(m, m.parts[0]);
  EXPECT_NEAR(door.min[2], (0.5 - 0.05) / 2, 1e-6);
  EXPECT_NEAR(door.max[2], (0.6 - 0.05) / 2, 1e-6);
  EXPECT_NEAR(door.max[1], 0.25, 1e-6);
  const hoifit::Aabb body = hoifit::bounding_box(m, m.base());
  EXPECT_NEAR(body.max[1] - body.min[1], 1.0, 1e-6);  // the tall world z is canonical y
  // Hinge: world (-0.55, 0.5, z) vertical -> canonical (-0.5, y, 0.55) shifted and scaled.
  expect_vec(m.joints[0].origin, {-0.25, -0.25, (0.55 - 0.05) / 2});
  expect_vec(m.joints[0].axis, {0, 1, 0});
}

// The cabinet with its drawer's joint as SAPIEN's screw joints are: joint_1 (of type
// `helper_joint`) -> link_1_helper (no mesh, no semantics line) -> continuous -> link_1.
std::string cabinet_with_screw_joint(const std::string& helper_joint) {
  return replaced(kCabinetUrdf, R"(<joint name="joint_1" type="prismatic">
		<origin xyz="0 -0.5 0" rpy="1.5707963267948966 0 0"/>
		<axis xyz="0 1 0"/>
		<child link="link_1"/>)",
                  R"(<link name="link_1_helper"/>
	<joint name="joint_6" type="continuous">
		<axis xyz="0 1 0"/>
		<child link="link_1"/>
		<parent link="link_1_helper"/>
	</joint>
	<joint name="joint_1" type=")" + helper_joint + R"(">
		<origin xyz="0 -0.5 0" rpy="1.5707963267948966 0 0"/>
		<axis xyz="0 1 0"/>
		<child link="link_1_helper"/>)");
}

TEST_F(PartnetImport, HelperLinkTakesItsChildsLabel) {
  // A prismatic screw joint: the slider is kept, with link_1's label and meshes.
  write_text(src_ / "mobility.urdf", cabinet_with_screw_joint("prismatic"));
  std::vector<std::string> warnings;
  const ArticulatedModel m = hoifit::import_partnet(src_, collecting(warnings));
  EXPECT_TRUE(warnings.empty()) << warnings[0];  // link_1 is not a continuous drawer
  ASSERT_EQ(m.movable_count(), 2u);
  EXPECT_EQ(m.joints[1].type, hoifit::JointType::Prismatic);
  EXPECT_TRUE(same_points(part_vertices(m, 1), box_points({0, -0.5, 0.1}, {2, 1, 1}, 2)));
}

TEST_F(PartnetImport, ContinuousDrawerBelowAFixedHelperIsNamed) {
  // The helper fixed to the body: nothing moves the drawer but its continuous joint, so it
  // is not imported, and the warning names it.
  write_text(src_ / "mobility.urdf", cabinet_with_screw_joint("fixed"));
  std::vector<std::string> warnings;
  const ArticulatedModel m = hoifit::import_partnet(src_, collecting(warnings));
  ASSERT_EQ(m.movable_count(), 1u);  // the door
  EXPECT_EQ(m.joints[0].type, hoifit::JointType::Revolute);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_TRUE(message_has(warnings[0], {"continuous", "not imported", "'link_1' 'drawer'"}))
      << warnings[0];
}

TEST(PartnetImportLabels, Classification) {
  using hoifit::PartnetPartKind;
  EXPECT_EQ(hoifit::classify_partnet_label("door"), PartnetPartKind::Door);
  EXPECT_EQ(hoifit::classify_partnet_label("rotation_door"), PartnetPartKind::Door);
  EXPECT_EQ(hoifit::classify_partnet_label("translation_door"), PartnetPartKind::Door);
  EXPECT_EQ(hoifit::classify_partnet_label("drawer"), PartnetPartKind::Drawer);
  EXPECT_EQ(hoifit::classify_partnet_label("lid"), PartnetPartKind::Lid);
  EXPECT_EQ(hoifit::classify_partnet_label("rotation_lid"), PartnetPartKind::Lid);
  EXPECT_EQ(hoifit::classify_partnet_label("screen"), PartnetPartKind::Lid);
  EXPECT_FALSE(hoifit::classify_partnet_label("knob"));
  EXPECT_FALSE(hoifit::classify_partnet_label("button"));
  EXPECT_FALSE(hoifit::classify_partnet_label("furniture_body"));
  EXPECT_FALSE(hoifit::classify_partnet_label("doorknob"));  // a word, not a substring
  EXPECT_FALSE(hoifit::classify_partnet_label(""));
}

// ---------------------------------------------------------------------------------------
// Simplification: a dense sphere body and a dense door, 23072 triangles -> about 2500.

// The silhouettes of `models` (canonical frame) seen from 8 directions around the model
// (azimuths 0, 45, ... 315 degrees, elevation alternately +25 and -25 degrees) at 256 x 256:
// result[view][model] is the coverage.
std::vector<std::vector<std::vector<uint8_t>>> silhouettes(
    const std::vector<ArticulatedModel>& models) {
  constexpr uint32_t kSize = 256;
  constexpr int kViews = 8;
  auto scene = std::make_shared<hoifit::RasterScene>();
  scene->width = scene->height = kSize;
  for (const ArticulatedModel& m : models)
    scene->models.push_back({uint32_t(m.vertices.size()), m.triangles});
  std::vector<hoifit::RasterItem> items;
  std::vector<float> vertices;
  for (int view = 0; view < kViews; ++view) {
    const double az = view * kPi / 4, el = (view % 2 ? -25 : 25) * kPi / 180;
    for (size_t k = 0; k < models.size(); ++k) {
      hoifit::RasterItem item;
      item.model = uint32_t(k);
      item.vertex_offset = uint32_t(vertices.size() / 3);
      item.K = {300.0f, 300.0f, kSize / 2.0f, kSize / 2.0f};
      items.push_back(item);
      for (const auto& v : models[k].vertices) {
        // Turn about y by az, then about x by el, and put the model 3 units ahead.
        const double x1 = std::cos(az) * v[0] + std::sin(az) * v[2];
        const double z1 = -std::sin(az) * v[0] + std::cos(az) * v[2];
        const double y2 = std::cos(el) * v[1] - std::sin(el) * z1;
        const double z2 = std::sin(el) * v[1] + std::cos(el) * z1;
        vertices.insert(vertices.end(), {float(x1), float(-y2), float(z2 + 3.0)});
      }
    }
  }
  auto raster = hoifit::make_cpu_rasterizer(2);
  raster->set_scene(scene);
  const hoifit::HardResult hard = raster->render_hard(items, vertices);
  std::vector<std::vector<std::vector<uint8_t>>> out(kViews);
  const size_t pixels = size_t(kSize) * kSize;
  for (int view = 0; view < kViews; ++view)
    for (size_t k = 0; k < models.size(); ++k) {
      const size_t item = size_t(view) * models.size() + k;
      out[size_t(view)].emplace_back(hard.coverage.begin() + long(item * pixels),
                                     hard.coverage.begin() + long((item + 1) * pixels));
    }
  return out;
}

double iou(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  size_t both = 0, either = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    both += a[i] && b[i];
    either += a[i] || b[i];
  }
  return either == 0 ? 1.0 : double(both) / double(either);
}

void write_dense_model(const fs::path& dir) {
  write_text(dir / "mobility.urdf", R"(<robot name="dense">
  <link name="base"/>
  <link name="link_1">
    <visual><geometry><mesh filename="textured_objs/original-1.obj"/></geometry></visual>
  </link>
  <link name="link_0">
    <visual>
      <origin xyz="-0.4 0 0.05"/>
      <geometry><mesh filename="textured_objs/original-2.obj"/></geometry>
    </visual>
  </link>
  <joint name="joint_1" type="fixed">
    <origin rpy="1.570796326794897 0 -1.570796326794897" xyz="0 0 0"/>
    <parent link="base"/><child link="link_1"/>
  </joint>
  <joint name="joint_0" type="revolute"><origin xyz="0.4 0 1"/><axis xyz="0 1 0"/>
    <parent link="link_1"/><child link="link_0"/><limit lower="0" upper="1.5"/></joint>
</robot>)");
  write_text(dir / "semantics.txt", "link_0 hinge door\nlink_1 heavy body\n");
  write_text(dir / "mobility_v2.json", "[]");
  const hoifit::SimpleMesh sphere = hoifit::make_uv_sphere(1.0f, 100, 101);  // 20000 triangles
  fs::create_directories(dir / "textured_objs");
  hoifit::write_obj(dir / "textured_objs" / "original-1.obj", {sphere.vertices, sphere.triangles});
  write_box(dir / "textured_objs" / "original-2.obj", 0.8, 1.2, 0.1, 16);  // 3072 triangles
}

TEST(PartnetImportSimplify, DenseModelKeepsItsSilhouette) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "30003";
  write_dense_model(dir);
  const ArticulatedModel full = hoifit::import_partnet(dir, options("dishwasher", 10'000'000));
  ASSERT_EQ(full.triangles.size(), 23072u);
  const ArticulatedModel simple = hoifit::import_partnet(dir, options("dishwasher", 2500));

  // About the target in all, each part near its share (3072 / 23072 of it for the door).
  EXPECT_NEAR(double(simple.triangles.size()), 2500.0, 250.0);
  const double door_triangles = simple.parts[0].triangle_end - simple.parts[0].triangle_begin;
  EXPECT_NEAR(door_triangles, 2500.0 * 3072 / 23072, 40.0);
  // Same frame: the box of the simplified model lies within the full one's, nearly equal.
  const hoifit::Aabb a = hoifit::bounding_box(full), b = hoifit::bounding_box(simple);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(a.min[i], b.min[i], 0.01) << i;
    EXPECT_NEAR(a.max[i], b.max[i], 0.01) << i;
  }
  // Parts stay apart and the joint is the same.
  EXPECT_EQ(simple.parts.size(), 2u);
  EXPECT_EQ(simple.joints[0].origin, full.joints[0].origin);

  const auto views = silhouettes({full, simple});
  double worst = 1.0;
  std::string figures;
  for (size_t v = 0; v < views.size(); ++v) {
    const double value = iou(views[v][0], views[v][1]);
    EXPECT_GE(value, 0.95) << "view " << v;
    worst = std::min(worst, value);
    char text[16];
    std::snprintf(text, sizeof text, " %.4f", value);
    figures += text;
  }
  RecordProperty("silhouette_iou", figures);
  RecordProperty("triangles", std::to_string(simple.triangles.size()));
  std::printf("[ info     ] %zu -> %zu triangles; IoU per view:%s (worst %.4f)\n",
              full.triangles.size(), simple.triangles.size(), figures.c_str(), worst);
}

// ---------------------------------------------------------------------------------------
// Real-data quirks: two-sided faces, missing or empty visuals, bad axes on knobs, bodies of
// many pieces, doors on continuous joints, odd names and annotations.

// A flat sheet x [-0.5, 0.5], y [-1, 1], z = 0 of n x n quads as SSTK writes it (mtllib, o,
// vt, vn, usemtl, f i/j/k); `two_sided` repeats every triangle afterwards with its winding
// reversed, as the released OBJs do.
std::string sheet_obj(uint32_t n, bool two_sided) {
  std::string text = "mtllib original.mtl\no sheet\n";
  for (uint32_t i = 0; i <= n; ++i)
    for (uint32_t j = 0; j <= n; ++j) {
      char line[96];
      std::snprintf(line, sizeof line, "v %.9g %.9g 0\n", -0.5 + double(i) / n, -1.0 + 2.0 * j / n);
      text += line;
    }
  text += "vt 0 0\nvn 0 0 1\nusemtl a\n";
  std::vector<std::array<uint32_t, 3>> triangles;
  for (uint32_t i = 0; i < n; ++i)
    for (uint32_t j = 0; j < n; ++j) {
      const uint32_t a = i * (n + 1) + j + 1, b = a + n + 1;
      triangles.push_back({a, b, b + 1});
      triangles.push_back({a, b + 1, a + 1});
    }
  if (two_sided)
    for (size_t t = triangles.size(); t-- > 0;)
      triangles.push_back({triangles[t][2], triangles[t][1], triangles[t][0]});
  for (const auto& t : triangles)
    text += "f " + std::to_string(t[0]) + "/1/1 " + std::to_string(t[1]) + "/1/1 " +
            std::to_string(t[2]) + "/1/1\n";
  return text;
}

TEST_F(PartnetImport, TwoSidedSheetImportsLikeTheOneSidedOne) {
  // The door as an open sheet of 3200 triangles, simplified (1000 in all): drawn twice, its
  // border would no longer be a border and the simplifier would erode it.
  const fs::path door = src_ / "textured_objs" / "original-1.obj";
  write_text(door, sheet_obj(40, false));
  const ArticulatedModel one = hoifit::import_partnet(src_, options("storage_prismatic", 1000));
  write_text(door, sheet_obj(40, true));
  const ArticulatedModel two = hoifit::import_partnet(src_, options("storage_prismatic", 1000));
  ASSERT_LT(two.triangles.size(), 1100u);  // simplified
  std::set<std::array<uint32_t, 3>> seen;
  for (std::array<uint32_t, 3> t : two.triangles) {
    std::sort(t.begin(), t.end());
    EXPECT_TRUE(seen.insert(t).second) << "triangle " << t[0] << " " << t[1] << " " << t[2];
  }
  const hoifit::Aabb a = hoifit::bounding_box(one, one.parts[0]);
  const hoifit::Aabb b = hoifit::bounding_box(two, two.parts[0]);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(a.min[i], b.min[i], 1e-6) << i;
    EXPECT_NEAR(a.max[i], b.max[i], 1e-6) << i;
  }
  // The sheet spans the door's x [-1, 1] (canonical x [-0.5, 0.5]), and the first copy of
  // each face is kept: the same model.
  EXPECT_NEAR(b.min[0], -0.5, 1e-6);
  EXPECT_NEAR(b.max[0], 0.5, 1e-6);
  EXPECT_EQ(two.vertices, one.vertices);
  EXPECT_EQ(two.triangles, one.triangles);
}

TEST_F(PartnetImport, MissingOrEmptyVisualIsLeftOutWithAWarning) {
  fs::remove(src_ / "textured_objs" / "original-4.obj");      // the knob: missing
  write_text(src_ / "textured_objs" / "original-5.obj", "");  // the button: empty
  std::vector<std::string> warnings;
  const ArticulatedModel m = hoifit::import_partnet(src_, collecting(warnings));
  ASSERT_EQ(m.movable_count(), 2u);
  EXPECT_TRUE(same_points(part_vertices(m, 0), box_points({0, 0.5, 0.55}, {2, 1, 0.1}, 1)));
  std::vector<Vec3> base = box_points({0, 0, 0}, {2, 2, 1}, 1);
  const std::vector<Vec3> tiny = box_points({0, 0, 0}, {0.02, 0.02, 0.02}, 1);
  base.insert(base.end(), tiny.begin(), tiny.end());
  EXPECT_TRUE(same_points(part_vertices(m, 2), base));
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_TRUE(message_has(warnings[0], {"mobility.urdf:line 29", "link 'link_3' visual",
                                        "'textured_objs/original-4.obj'", "no such file"}));
  EXPECT_TRUE(message_has(warnings[1], {"mobility.urdf:line 36", "link 'link_4' visual",
                                        "'textured_objs/original-5.obj'", "no vertices"}));

  // A movable part left with no triangles fails, naming it and its meshes.
  fs::remove(src_ / "textured_objs" / "original-1.obj");
  EXPECT_TRUE(throws_with([&] { hoifit::import_partnet(src_, collecting(warnings)); },
                          {"10001", "part 'link_0' has no triangles",
                           "'textured_objs/original-1.obj', 'textured_objs/original-4.obj'"}));
  // So does the base (the tiny door relabelled a knob, so that it is no part of its own).
  write_cabinet(src_);
  write_text(src_ / "semantics.txt",
             replaced(kCabinetSemantics, "hinge rotation_door", "hinge knob"));
  for (const char* obj : {"original-3.obj", "original-5.obj", "original-6.obj"})
    fs::remove(src_ / "textured_objs" / obj);
  EXPECT_TRUE(throws_with([&] { hoifit::import_partnet(src_, collecting(warnings)); },
                          {"10001", "the base", "no triangle"}));
  // An OBJ that does not parse stays an error.
  write_cabinet(src_);
  write_text(src_ / "textured_objs" / "original-4.obj", "v 0 0 0\nf 1 2 3\n");
  EXPECT_TRUE(throws_with([&] { hoifit::import_partnet(src_, collecting(warnings)); },
                          {"mobility.urdf:line 29", "link 'link_3' visual", "original-4.obj"}));
}

// The dense model's door and a body of n x n x n separate cubes of the given size, 0.3
// apart, 108 triangles each: the edge-collapse simplifier removes no piece, and stops far
// above its share.
void write_many_pieces_model(const fs::path& dir, int n, float size) {
  write_dense_model(dir);
  hoifit::SimpleMesh body;
  const float middle = 0.5f * float(n - 1);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        hoifit::SimpleMesh cube = hoifit::make_box(size, size, size, 3);
        const auto base = uint32_t(body.vertices.size());
        for (auto v : cube.vertices)
          body.vertices.push_back({v[0] + 0.3f * (float(i) - middle),
                                   v[1] + 0.3f * (float(j) - middle),
                                   v[2] + 0.3f * (float(k) - middle)});
        for (const auto& t : cube.triangles)
          body.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
      }
  hoifit::write_obj(dir / "textured_objs" / "original-1.obj", {body.vertices, body.triangles});
}

TEST(PartnetImportSimplify, ManySeparatePiecesComeNearTheTargetOrWarn) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "30004";
  write_many_pieces_model(dir, 7, 0.1f);  // 37044 triangles in the body
  std::vector<std::string> warnings;
  const ArticulatedModel m = hoifit::import_partnet(dir, collecting(warnings, "dishwasher", 2500));
  std::printf("[ info     ] 40116 -> %zu triangles\n", m.triangles.size());
  EXPECT_LE(double(m.triangles.size()), 1.5 * 2500);
  EXPECT_TRUE(warnings.empty()) << warnings[0];
  // Within the original's box, and deterministic.
  const hoifit::Aabb box = hoifit::bounding_box(m);
  for (int i = 0; i < 3; ++i) EXPECT_LE(box.max[i] - box.min[i], 1.0 + 1e-6) << i;
  const ArticulatedModel again =
      hoifit::import_partnet(dir, collecting(warnings, "dishwasher", 2500));
  EXPECT_EQ(again.vertices, m.vertices);
  EXPECT_EQ(again.triangles, m.triangles);

  // A target the error bound does not let it reach (125 larger cubes, 13500 triangles, to
  // 100 in all): a one-line warning with the count.
  write_many_pieces_model(dir, 5, 0.2f);
  warnings.clear();
  const ArticulatedModel over =
      hoifit::import_partnet(dir, collecting(warnings, "dishwasher", 100));
  std::printf("[ info     ] target 100 -> %zu triangles\n", over.triangles.size());
  ASSERT_GT(double(over.triangles.size()), 1.5 * 100);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_TRUE(message_has(warnings[0], {"30004", std::to_string(over.triangles.size()) +
                                                     " triangles, far over the target of 100"}));
}

TEST_F(PartnetImport, DoorOnAContinuousJointIsNamed) {
  // The door's hinge made continuous: not imported (no limits), with a warning.
  const std::string urdf = replaced(kCabinetUrdf, R"(<joint name="joint_0" type="revolute">)",
                                    R"(<joint name="joint_0" type="continuous">)");
  write_text(src_ / "mobility.urdf", urdf);
  std::vector<std::string> warnings;
  const ArticulatedModel m = hoifit::import_partnet(src_, collecting(warnings));
  ASSERT_EQ(m.movable_count(), 1u);
  EXPECT_EQ(m.joints[0].type, hoifit::JointType::Prismatic);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_TRUE(message_has(warnings[0], {"10001", "continuous", "not imported", "'link_0' 'door'"}));
  // With nothing else to move, the error names it.
  write_text(src_ / "semantics.txt", replaced(kCabinetSemantics, "slider drawer", "slider button"));
  EXPECT_TRUE(throws_with([&] { hoifit::import_partnet(src_, collecting(warnings)); },
                          {"no door, drawer or lid",
                           "continuous joints, not imported: "
                           "'link_0' 'door'"}));
}

TEST_F(PartnetImport, NullNameInTheAnnotationIsSkipped) {
  write_text(src_ / "mobility_v2.json",
             replaced(kCabinetMobility, R"("name": "knob")", R"("name": null)"));
  EXPECT_EQ(hoifit::import_partnet(src_, options()).movable_count(), 2u);
}

// ---------------------------------------------------------------------------------------
// Broken inputs: one line, naming the file (and the line where there is one).

class PartnetImportBroken : public PartnetImport {
 protected:
  testing::AssertionResult fails(const std::vector<std::string_view>& parts) {
    return throws_with([&] { hoifit::import_partnet(src_, options()); }, parts);
  }
  void urdf(const std::string& text) { write_text(src_ / "mobility.urdf", text); }
  void urdf_replace(std::string_view from, std::string_view to) {
    urdf(replaced(kCabinetUrdf, from, to));
  }
};

TEST_F(PartnetImportBroken, MissingFiles) {
  fs::remove(src_ / "mobility.urdf");
  EXPECT_TRUE(fails({"mobility.urdf", "no such file"}));
  write_cabinet(src_);
  fs::remove(src_ / "semantics.txt");
  EXPECT_TRUE(fails({"semantics.txt", "no such file"}));
  write_cabinet(src_);
  fs::remove(src_ / "mobility_v2.json");
  EXPECT_TRUE(fails({"mobility_v2.json", "no such file"}));
  write_cabinet(src_);
  // The drawer's only mesh (a missing visual is left out, but the part has nothing left).
  fs::remove(src_ / "textured_objs" / "original-2.obj");
  EXPECT_TRUE(fails({"10001", "part 'link_1' has no triangles", "missing or empty",
                     "'textured_objs/original-2.obj'"}));
  EXPECT_TRUE(throws_with([&] { hoifit::import_partnet(tmp_.path() / "nothing", options()); },
                          {"nothing", "no such model folder"}));
}

TEST_F(PartnetImportBroken, MalformedUrdf) {
  urdf(std::string(kCabinetUrdf).substr(0, 400));
  EXPECT_TRUE(fails({"mobility.urdf:line", "malformed XML"}));
  urdf("<?xml version=\"1.0\"?>\n<robo/>\n");
  EXPECT_TRUE(fails({"mobility.urdf", "not <robot>"}));
  urdf_replace(R"(<origin xyz="1 0 0.5")", R"(<origin xyz="1 0")");
  EXPECT_TRUE(fails({"mobility.urdf:line 51", "joint 'joint_0' origin xyz", "expected 3 numbers"}));
  urdf_replace(R"(<origin xyz="1 0 0.5")", R"(<origin xyz="1 zero 0.5")");
  EXPECT_TRUE(fails({"mobility.urdf:line 51", "not a number list"}));
  urdf_replace(R"(type="continuous")", R"(type="hinge")");
  EXPECT_TRUE(fails({"mobility.urdf:line", "joint 'joint_3'", "unknown type 'hinge'"}));
  urdf_replace(R"(<limit lower="0" upper="0.8"/>)", "");
  EXPECT_TRUE(fails({"mobility.urdf:line 57", "joint 'joint_1'", "no <limit>"}));
  urdf_replace(R"(<limit lower="0" upper="0.8"/>)", R"(<limit lower="0.8" upper="0"/>)");
  EXPECT_TRUE(fails({"mobility.urdf:line", "joint 'joint_1'", "lower > upper"}));
  urdf_replace(R"(<axis xyz="0 1 0"/>
		<child link="link_1"/>)",
               R"(<axis xyz="0 0 0"/>
		<child link="link_1"/>)");
  EXPECT_TRUE(fails({"mobility.urdf:line", "joint 'joint_1'", "zero axis"}));
  urdf_replace(R"(<link name="link_5">)", R"(<link name="link_4">)");
  EXPECT_TRUE(fails({"mobility.urdf:line", "duplicate link name 'link_4'"}));
}

TEST_F(PartnetImportBroken, NonFiniteNumbers) {
  urdf_replace(R"(<origin xyz="1 0 0.5")", R"(<origin xyz="1 nan 0.5")");
  EXPECT_TRUE(fails({"mobility.urdf:line 51", "non-finite"}));
  urdf_replace(R"(<origin xyz="0 0.1 0" rpy="0 0 1.5707963267948966"/>)",
               R"(<origin xyz="0 0.1 0" rpy="0 inf 1.5707963267948966"/>)");
  EXPECT_TRUE(fails({"mobility.urdf:line 14", "link 'link_1' visual origin rpy", "non-finite"}));
  write_cabinet(src_);
  write_text(src_ / "textured_objs" / "original-1.obj", "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n");
  EXPECT_TRUE(fails({"original-1.obj:line 2", "non-finite"}));
}

TEST_F(PartnetImportBroken, BadKinematicTree) {
  urdf_replace(R"(<child link="link_0"/>)", R"(<child link="link_9"/>)");
  EXPECT_TRUE(fails({"mobility.urdf:line 50", "joint 'joint_0'", "unknown child link 'link_9'"}));
  urdf_replace(R"(<parent link="link_0"/>)", R"(<parent link="link_8"/>)");
  EXPECT_TRUE(fails({"mobility.urdf:line", "joint 'joint_3'", "unknown parent link 'link_8'"}));
  // link_2 hangs from link_0, which hangs from link_2.
  urdf_replace(R"(<child link="link_2"/>
		<parent link="base"/>)",
               R"(<child link="link_2"/>
		<parent link="link_0"/>)");
  EXPECT_TRUE(fails({"mobility.urdf", "cycle"}));
  urdf_replace(R"(<child link="link_3"/>)", R"(<child link="link_4"/>)");
  EXPECT_TRUE(fails({"mobility.urdf:line", "joint 'joint_4'",
                     "link 'link_4' already has parent joint 'joint_3'"}));
  urdf_replace(R"(<link name="base"/>)", R"(<link name="base"/>
	<link name="stray"/>)");
  EXPECT_TRUE(fails({"mobility.urdf", "2 root links", "'base'", "'stray'"}));
}

TEST_F(PartnetImportBroken, BadSemanticsAndAnnotation) {
  write_text(src_ / "semantics.txt", "link_0 hinge door\nlink_1 drawer\n");
  EXPECT_TRUE(fails({"semantics.txt:line 2", "expected '<link> <joint kind> <label>'"}));
  write_text(src_ / "semantics.txt", "link_0 hinge door\nlink_0 hinge door\n");
  EXPECT_TRUE(fails({"semantics.txt:line 2", "link 'link_0' is listed twice"}));
  write_text(src_ / "semantics.txt", std::string(kCabinetSemantics) + "link_7 hinge door\n");
  EXPECT_TRUE(fails({"semantics.txt", "link 'link_7' is not in mobility.urdf"}));
  write_cabinet(src_);
  write_text(src_ / "mobility_v2.json", "[{\"id\": 0, \"name\": \"door\"");
  EXPECT_TRUE(fails({"mobility_v2.json", "malformed JSON"}));
  write_text(src_ / "mobility_v2.json", "{\"id\": 0}");
  EXPECT_TRUE(fails({"mobility_v2.json", "expected a JSON array"}));
  write_text(src_ / "mobility_v2.json", "[{\"id\": \"zero\", \"name\": \"door\"}]");
  EXPECT_TRUE(fails({"mobility_v2.json", "entry 0", "\"id\""}));
}

TEST_F(PartnetImportBroken, NothingToMove) {
  std::string semantics = replaced(kCabinetSemantics, "hinge door", "hinge knob");
  semantics = replaced(semantics, "slider drawer", "slider button");
  write_text(src_ / "semantics.txt", semantics);
  EXPECT_TRUE(fails({"10001", "no door, drawer or lid", "'link_0' 'knob'"}));
}

TEST_F(PartnetImportBroken, BadMotionOnlyMattersForMovableParts) {
  // "None" in the knob's axis, a reversed limit on the button and the tiny door, no limit
  // and a zero axis nowhere that matters: the model imports as before.
  std::string text = replaced(kCabinetUrdf, R"(<axis xyz="0 0 1"/>
		<child link="link_3"/>)",
                              R"(<axis xyz="None 0 1"/>
		<child link="link_3"/>)");
  text =
      replaced(text, R"(<limit lower="0" upper="0.01"/>)", R"(<limit lower="0" upper="-z0.008"/>)");
  text = replaced(text, R"(<limit lower="0" upper="1"/>)", R"(<limit lower="1" upper="0"/>)");
  urdf(text);
  const ArticulatedModel m = hoifit::import_partnet(src_, options());
  write_cabinet(src_);
  const ArticulatedModel reference = hoifit::import_partnet(src_, options());
  EXPECT_EQ(m.vertices, reference.vertices);
  EXPECT_EQ(m.triangles, reference.triangles);
  ASSERT_EQ(m.movable_count(), 2u);
  // The door's own axis is checked, with its file and line.
  urdf_replace(R"(<axis xyz="1 0 0"/>)", R"(<axis xyz="None 0 0"/>)");
  EXPECT_TRUE(
      fails({"mobility.urdf:line 52", "joint 'joint_0' axis xyz", "not a number list 'None 0 0'"}));
}

TEST_F(PartnetImportBroken, NamesInMessagesAreQuoted) {
  // A link name holding a newline (&#10;) and one holding a control character.
  std::string text =
      replaced(kCabinetUrdf, R"(<link name="link_1">)", R"(<link name="link_1&#10;x">)");
  urdf(replaced(text, R"(<child link="link_1"/>)", R"(<child link="link_1&#10;x"/>)"));
  std::string semantics = replaced(kCabinetSemantics, "link_0 hinge door", "link_0 hinge knob");
  write_text(src_ / "semantics.txt", replaced(semantics, "link_1 slider drawer\n", ""));
  EXPECT_TRUE(fails({"no door, drawer or lid", "'link_0' 'knob'", "'link_1\\x0ax' ''"}));
  write_cabinet(src_);
  write_text(src_ / "semantics.txt", std::string(kCabinetSemantics) + "link_\x01 hinge door\n");
  EXPECT_TRUE(fails({"semantics.txt", "link 'link_\\x01' is not in mobility.urdf"}));
}

TEST_F(PartnetImportBroken, MeshPathOutsideTheModelFolder) {
  urdf_replace("textured_objs/original-3.obj", "textured_objs/../../original-3.obj");
  EXPECT_TRUE(fails({"mobility.urdf:line 24", "'textured_objs/../../original-3.obj'",
                     "not a path inside the model folder"}));
  urdf_replace("textured_objs/original-3.obj", "/tmp/original-3.obj");
  EXPECT_TRUE(fails({"mobility.urdf:line 24", "not a path inside the model folder"}));
}

TEST_F(PartnetImportBroken, BadOptions) {
  EXPECT_TRUE(throws_with([&] { hoifit::import_partnet(src_, options("a/b")); },
                          {"category 'a/b'", "not a plain folder name"}));
  EXPECT_TRUE(throws_with([&] { hoifit::import_partnet(src_, options("")); }, {"category"}));
}

// ---------------------------------------------------------------------------------------
// The command line: writes the layout, which reads back as the imported model.

int run(const std::string& args, const fs::path& log) {
  const std::string command = std::string("'") + HOIFIT_BINARY + "' import-partnet " + args +
                              " > '" + log.string() + "' 2>&1";
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST_F(PartnetImport, CommandLineWritesTheProcessedLayout) {
  const fs::path out = tmp_.path() / "cad";
  const fs::path log = tmp_.path() / "log.txt";
  ASSERT_EQ(
      run("'" + src_.string() + "' --category storage_prismatic --out '" + out.string() + "'", log),
      0)
      << hoifit::read_file(log);
  const fs::path dir = out / "storage_prismatic" / "10001";
  EXPECT_TRUE(fs::exists(dir / "motion.json"));
  for (const char* name :
       {"0_rescaled_sapien.obj", "1_rescaled_sapien.obj", "2_rescaled_sapien.obj"})
    EXPECT_TRUE(fs::exists(dir / "final" / name)) << name;
  EXPECT_NE(hoifit::read_file(log).find("2 movable part(s)"), std::string::npos);

  const ArticulatedModel read = hoifit::read_cad_model(dir);
  const ArticulatedModel imported = hoifit::import_partnet(src_, options());
  EXPECT_EQ(read.vertices, imported.vertices);
  EXPECT_EQ(read.triangles, imported.triangles);
  ASSERT_EQ(read.movable_count(), imported.movable_count());
  for (size_t k = 0; k < read.movable_count(); ++k) {
    EXPECT_EQ(read.joints[k].type, imported.joints[k].type);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(read.joints[k].origin[i], imported.joints[k].origin[i], 1e-9);
      EXPECT_NEAR(read.joints[k].axis[i], imported.joints[k].axis[i], 1e-9);
    }
    EXPECT_NEAR(read.joints[k].lower, imported.joints[k].lower, 1e-9);
    EXPECT_NEAR(read.joints[k].upper, imported.joints[k].upper, 1e-9);
    EXPECT_EQ(read.parts[k].contacts, imported.parts[k].contacts);
  }

  // Bad input: exit status 2, one line naming the file; nothing new written.
  write_text(src_ / "textured_objs" / "original-1.obj", "v 0 0\n");
  const fs::path out2 = tmp_.path() / "cad2";
  EXPECT_EQ(
      run("'" + src_.string() + "' --category storage_prismatic --out '" + out2.string() + "'",
          log),
      2);
  EXPECT_NE(hoifit::read_file(log).find("original-1.obj"), std::string::npos);
  EXPECT_FALSE(fs::exists(out2 / "storage_prismatic" / "10001"));
  EXPECT_EQ(run("'" + src_.string() + "' --out '" + out2.string() + "'", log), 2);
  EXPECT_NE(hoifit::read_file(log).find("--category"), std::string::npos);
  // A missing visual (the knob's): written, with a warning on stderr naming the file.
  write_cabinet(src_);
  fs::remove(src_ / "textured_objs" / "original-4.obj");
  EXPECT_EQ(
      run("'" + src_.string() + "' --category storage_prismatic --out '" + out2.string() + "'",
          log),
      0);
  const std::string printed = hoifit::read_file(log);
  EXPECT_NE(printed.find("warning: "), std::string::npos) << printed;
  EXPECT_NE(printed.find("original-4.obj': no such file"), std::string::npos) << printed;
}

}  // namespace
