// The body layout: SMPL/SPIN defaults, body.json overrides and their validation.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "hoifit/body.hpp"
#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using hoifit::BodyLayout;

namespace {

using hoifit::test::throws_with;
using TempDir = hoifit::test::TaggedTempDir<"hoifit_body">;  // /tmp/hoifit_body_XXXXXX

}  // namespace

TEST(BodyLayout, SmplDefaults) {
  const BodyLayout b;
  EXPECT_EQ(b.vertex_count, 6890u);
  EXPECT_EQ(b.joint_count, 49u);
  EXPECT_EQ(b.left_palm, 2005u);
  EXPECT_EQ(b.right_palm, 5466u);
  // REFERENCE.md §2: facing from 33, 28, 34, 27 and the arm 31; ground from 22, 30, 19, 25
  // and the leg 29.
  EXPECT_EQ(b.joints.right_shoulder, 33u);
  EXPECT_EQ(b.joints.left_hip, 28u);
  EXPECT_EQ(b.joints.left_shoulder, 34u);
  EXPECT_EQ(b.joints.right_hip, 27u);
  EXPECT_EQ(b.joints.right_wrist, 31u);
  EXPECT_EQ(b.joints.right_big_toe, 22u);
  EXPECT_EQ(b.joints.left_ankle, 30u);
  EXPECT_EQ(b.joints.left_big_toe, 19u);
  EXPECT_EQ(b.joints.right_ankle, 25u);
  EXPECT_EQ(b.joints.left_knee, 29u);
  EXPECT_DOUBLE_EQ(b.scale_to_cm(), 175.0 / 1.709);
  EXPECT_NO_THROW(hoifit::validate_body_layout(b, "defaults"));
}

TEST(BodyJson, OverridesOnlyTheKeysGiven) {
  const BodyLayout b = hoifit::parse_body_json(R"({
    "vertex_count": 500, "joint_count": 40,
    "palms": {"left": 10, "right": 499},
    "joints": {"right_wrist": 39, "left_knee": 0},
    "reference_height": 1.8, "height_cm": 180
  })",
                                               "body.json");
  EXPECT_EQ(b.vertex_count, 500u);
  EXPECT_EQ(b.joint_count, 40u);
  EXPECT_EQ(b.left_palm, 10u);
  EXPECT_EQ(b.right_palm, 499u);
  EXPECT_EQ(b.joints.right_wrist, 39u);
  EXPECT_EQ(b.joints.left_knee, 0u);
  EXPECT_EQ(b.joints.right_shoulder, 33u);  // not given: SPIN's
  EXPECT_DOUBLE_EQ(b.scale_to_cm(), 100.0);
  EXPECT_EQ(b.source, "body.json");

  const BodyLayout empty = hoifit::parse_body_json("{}", "empty.json");
  EXPECT_EQ(empty.vertex_count, 6890u);
  EXPECT_EQ(empty.right_palm, 5466u);
}

TEST(BodyJson, BrokenFilesNameTheFileAndTheProblem) {
  struct Case {
    const char* text;
    std::vector<std::string> parts;
  };
  const std::vector<Case> cases = {
      {"{", {"b.json: not valid JSON"}},
      {"[1, 2]", {"b.json: expected a JSON object"}},
      {R"({"vertex_cont": 10})", {"b.json: unknown key \"vertex_cont\""}},
      {R"({"vertex_count": -1})",
       {"b.json: vertex_count: expected a non-negative integer, found -1"}},
      {R"({"vertex_count": 10.5})", {"vertex_count: expected a non-negative integer"}},
      {R"({"vertex_count": 0})", {"vertex_count must be positive"}},
      {R"({"joint_count": 99999999999})", {"joint_count: expected a non-negative integer"}},
      // The palms keep SMPL's indices unless given, and 2005 is no vertex of 500.
      {R"({"vertex_count": 500})", {"b.json: palms.left 2005 is not a vertex (vertex_count 500)"}},
      {R"({"palms": {"left": 1, "middle": 2}})", {"palms: unknown key \"middle\""}},
      {R"({"palms": [1, 2]})", {"palms: expected an object"}},
      {R"({"joints": {"nose": 1}})", {"joints: unknown joint \"nose\"", "right_shoulder"}},
      {R"({"joint_count": 30})", {"joints.right_shoulder 33 is not a joint (joint_count 30)"}},
      {R"({"joints": {"left_hip": "28"}})", {"joints.left_hip: expected a non-negative integer"}},
      {R"({"reference_height": 0})", {"reference_height must be a positive finite number"}},
      {R"({"height_cm": "tall"})", {"height_cm: expected a number"}},
  };
  for (const Case& c : cases) {
    EXPECT_TRUE(throws_with([&] { hoifit::parse_body_json(c.text, "b.json"); }, c.parts)) << c.text;
  }
}

TEST(BodyJson, VideoFolderWithAndWithoutBodyJson) {
  TempDir dir;
  const BodyLayout smpl = hoifit::body_layout_for(dir.path());
  EXPECT_EQ(smpl.source, "SMPL defaults");
  EXPECT_EQ(smpl.vertex_count, 6890u);

  const fs::path path = dir.path() / "body.json";
  hoifit::write_file_atomic(path, R"({"vertex_count": 3000, "palms": {"left": 1, "right": 2}})");
  const BodyLayout custom = hoifit::body_layout_for(dir.path());
  EXPECT_EQ(custom.vertex_count, 3000u);
  EXPECT_EQ(custom.source, path.string());

  hoifit::write_file_atomic(path, R"({"vertex_count": 3000, "palms": {"left": 1}})");
  EXPECT_TRUE(
      throws_with([&] { hoifit::body_layout_for(dir.path()); },
                  {path.string() + ": palms.right 5466 is not a vertex (vertex_count 3000)"}));
}
