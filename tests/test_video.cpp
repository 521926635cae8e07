// The D3D-HOI video folder reader: 3d_info.txt and jointstate.txt parsing, images and
// masks, a complete folder written here and read back, the frame-matching rule, the
// "no human" cases, a corpus of broken folders (each error naming the file and the
// problem, both when the first error throws and when every problem is collected), and
// `hoifit inspect`.
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/npy.hpp"
#include "hoifit/obj.hpp"
#include "hoifit/video.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using hoifit::Severity;
using hoifit::Video;

namespace {

using hoifit::test::message_has;
using hoifit::test::throws_bad_input_with;
using TempDir = hoifit::test::TaggedTempDir<"hoifit_video">;  // /tmp/hoifit_video_XXXXXX

// Passes when the video has a problem of `severity` whose message contains every part.
testing::AssertionResult has_problem(const Video& v, Severity severity,
                                     const std::vector<std::string>& parts) {
  std::string all;
  for (const hoifit::VideoProblem& p : v.problems) {
    if (p.severity == severity && message_has(p.message, parts)) return testing::AssertionSuccess();
    all += "\n  " + p.message;
  }
  return testing::AssertionFailure() << "no such problem among:" << all;
}

std::string problems_text(const Video& v) {
  std::string all;
  for (const hoifit::VideoProblem& p : v.problems) all += "\n  " + p.message;
  return all;
}

void write_image(const fs::path& path, int width, int height, int channels,
                 const std::vector<std::uint8_t>& pixels) {
  auto out = OIIO::ImageOutput::create(path.string());
  if (!out) throw std::runtime_error("no image writer for " + path.string());
  const OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT8);
  if (!out->open(path.string(), spec) || !out->write_image(OIIO::TypeDesc::UINT8, pixels.data()) ||
      !out->close()) {
    throw std::runtime_error("cannot write " + path.string() + ": " + out->geterror());
  }
}

// A smooth RGB test frame (JPEG compresses it with small errors only).
void write_frame(const fs::path& path, int width, int height) {
  std::vector<std::uint8_t> pixels(std::size_t(width) * height * 3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      std::uint8_t* p = &pixels[(std::size_t(y) * width + x) * 3];
      p[0] = std::uint8_t(255 * x / width);
      p[1] = std::uint8_t(255 * y / height);
      p[2] = 128;
    }
  }
  write_image(path, width, height, 3, pixels);
}

// Frame t's mask: a 4x4 square at (t + 2, t + 3), as uint8 0/1.
std::vector<std::uint8_t> mask_pixels(int size, int t) {
  std::vector<std::uint8_t> m(std::size_t(size) * size, 0);
  for (int y = t + 3; y < t + 7 && y < size; ++y) {
    for (int x = t + 2; x < t + 6 && x < size; ++x) m[std::size_t(y) * size + x] = 1;
  }
  return m;
}

// Frame t's smplv2d values: vertex i at (100 t + i, i / 2).
std::vector<float> vertices_2d(std::uint32_t vertices, int t) {
  std::vector<float> v;
  for (std::uint32_t i = 0; i < vertices; ++i) {
    v.push_back(float(100 * t + int(i)));
    v.push_back(float(i) / 2);
  }
  return v;
}

// Frame t's smplmesh: vertex i at (i / 10, t, 1), two triangles.
hoifit::ObjMesh body_mesh(std::uint32_t vertices, int t) {
  hoifit::ObjMesh mesh;
  for (std::uint32_t i = 0; i < vertices; ++i)
    mesh.positions.push_back({float(i) / 10, float(t), 1});
  mesh.triangles = {{0, 1, 2}, {2, 3, 4}};
  return mesh;
}

// Frame t's joints3d values (float64): joint j at (j, t, -j).
std::vector<double> joints(int t) {
  std::vector<double> v;
  for (int j = 0; j < 49; ++j) {
    v.push_back(j);
    v.push_back(t);
    v.push_back(-j);
  }
  return v;
}

// 3d_info.txt as the annotation tool writes its lines; tests replace lines to break it.
std::vector<std::string> info_lines() {
  return {"yaw: 0.0",         "pitch: 0.0",
          "roll: 0.0",        "rot_alpha: 0.12",
          "rot_beta: -1.571", "rot_gamma: 0.0",
          "x_offset: -0.25",  "y_offset: 0.3",
          "z_offset: 2.1",    "obj_size: 60.0,85.5,62.0",
          "cad: 10797",       "part: 1",
          "focal_x: 983",     "focal_y: 983"};
}

std::string join_lines(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& l : lines) text += l + "\n";
  return text;
}

std::string frame_name(int t) {
  char name[32];
  std::snprintf(name, sizeof name, "%04d", t + 1);
  return name;
}

struct VideoSpec {
  int frames = 3;
  int width = 64, height = 36;
  int mask_size = 16;
  std::uint32_t vertices = 10;  // with body_json; 6890 (SMPL) without
  bool body_json = true;
  bool ground_truth = true;
};

// Writes a complete, valid video folder. Frame t (0-based) is numbered t + 1 in every
// folder: frames/images-0001.jpg, gt_mask/0001_object_mask.npy (frame 0's as bool, the
// others uint8), smplv2d/0001.npy (float32), smplmesh/0001.obj, joints3d/0001.npy
// (float64).
void write_video(const fs::path& dir, const VideoSpec& spec = {}) {
  fs::create_directories(dir);
  for (const char* sub : {"frames", "gt_mask", "smplv2d", "smplmesh", "joints3d"}) {
    fs::create_directories(dir / sub);
  }
  const std::uint32_t vertices = spec.body_json ? spec.vertices : 6890;
  if (spec.body_json) {
    hoifit::write_file_atomic(
        dir / "body.json", R"({"vertex_count": )" + std::to_string(vertices) +
                               R"(, "palms": {"left": 2, "right": 7}, "reference_height": 1.75})");
  }
  if (spec.ground_truth) {
    hoifit::write_file_atomic(dir / "3d_info.txt", join_lines(info_lines()));
    std::string state;
    for (int t = 0; t < spec.frames; ++t) state += std::to_string(10 * t) + "\n";
    hoifit::write_file_atomic(dir / "jointstate.txt", state);
  }
  const std::size_t s = std::size_t(spec.mask_size);
  for (int t = 0; t < spec.frames; ++t) {
    const std::string n = frame_name(t);
    write_frame(dir / "frames" / ("images-" + n + ".jpg"), spec.width, spec.height);
    const std::vector<std::uint8_t> mask = mask_pixels(spec.mask_size, t);
    const fs::path mask_path = dir / "gt_mask" / (n + "_object_mask.npy");
    if (t == 0) {
      const std::unique_ptr<bool[]> flags(new bool[mask.size()]);
      for (std::size_t i = 0; i < mask.size(); ++i) flags[i] = mask[i] != 0;
      hoifit::write_npy(mask_path, {s, s}, flags.get());
    } else {
      hoifit::write_npy(mask_path, {s, s}, mask.data());
    }
    hoifit::write_npy(dir / "smplv2d" / (n + ".npy"), {vertices, 2},
                      vertices_2d(vertices, t).data());
    hoifit::write_obj(dir / "smplmesh" / (n + ".obj"), body_mesh(vertices, t));
    hoifit::write_npy(dir / "joints3d" / (n + ".npy"), {49, 3}, joints(t).data());
  }
}

Video load_collecting(const fs::path& dir) {
  return hoifit::load_video(dir, hoifit::VideoLoadOptions{.collect_problems = true});
}

}  // namespace

// ---------------------------------------------------------------------------------------
// 3d_info.txt
// ---------------------------------------------------------------------------------------

TEST(VideoInfo, ReadsTheAnnotationToolsLayout) {
  const hoifit::ObjectAnnotation a = hoifit::parse_3d_info(join_lines(info_lines()), "3d_info.txt");
  EXPECT_DOUBLE_EQ(a.pitch, 0.12);
  EXPECT_DOUBLE_EQ(a.yaw, -1.571);
  EXPECT_DOUBLE_EQ(a.roll, 0.0);
  EXPECT_DOUBLE_EQ(a.translation_m[0], -0.25);
  EXPECT_DOUBLE_EQ(a.translation_m[1], 0.3);
  EXPECT_DOUBLE_EQ(a.translation_m[2], 2.1);
  EXPECT_DOUBLE_EQ(a.dimensions_cm[0], 60.0);
  EXPECT_DOUBLE_EQ(a.dimensions_cm[1], 85.5);
  EXPECT_DOUBLE_EQ(a.dimensions_cm[2], 62.0);
  EXPECT_EQ(a.cad_model_id, "10797");
  EXPECT_EQ(a.part_id, 1u);
  EXPECT_DOUBLE_EQ(a.focal_x, 983.0);
  EXPECT_DOUBLE_EQ(a.focal_y, 983.0);
}

TEST(VideoInfo, TakesTheFirstNumbersOfEachLineLikeTheReference) {
  std::vector<std::string> lines = info_lines();
  lines[3] = "0.5 0.7 trailing numbers are ignored";
  lines[4] = "-.25";                  // a fraction without an integer part
  lines[5] = "\troll=+1.5e-1 rad\r";  // CRLF, a '+' sign, an exponent
  lines[6] = "x: -3";                 // the sign of an integer is kept (the reference drops it)
  lines[9] = "60 x 85.5 x 62 cm";
  lines[10] = "model 10797.";  // a '.' without digits after it ends the number
  lines[11] = "part id: 0";
  lines.push_back("a 15th line is not read: abc");
  const hoifit::ObjectAnnotation a = hoifit::parse_3d_info(join_lines(lines), "3d_info.txt");
  EXPECT_DOUBLE_EQ(a.pitch, 0.5);
  EXPECT_DOUBLE_EQ(a.yaw, -0.25);
  EXPECT_DOUBLE_EQ(a.roll, 0.15);
  EXPECT_DOUBLE_EQ(a.translation_m[0], -3.0);
  EXPECT_EQ(a.dimensions_cm, (std::array<double, 3>{60, 85.5, 62}));
  EXPECT_EQ(a.cad_model_id, "10797");
  EXPECT_EQ(a.part_id, 0u);

  // The last line needs no newline; the header lines may hold anything.
  lines = info_lines();
  lines[0] = lines[1] = lines[2] = "";
  std::string text = join_lines(lines);
  text.pop_back();
  EXPECT_EQ(hoifit::parse_3d_info(text, "3d_info.txt").focal_y, 983.0);
}

TEST(VideoInfo, BrokenFilesNameTheLineAndTheProblem) {
  struct Case {
    std::size_t line;  // 0-based line to replace
    std::string text;
    std::vector<std::string> parts;
  };
  const std::vector<Case> cases = {
      {3, "rot_alpha: abc", {"info.txt:line 4 (pitch, radians): no number in 'rot_alpha: abc'"}},
      {4, "", {"info.txt:line 5 (yaw, radians): no number in ''"}},
      {8, "z: 1e999", {"info.txt:line 9 (translation z, metres): '1e999' is out of range"}},
      {9, "obj_size: 60.0,85.5", {"line 10 (dimensions x y z, cm): expected 3 numbers, found 2"}},
      {9, "obj_size: 60,-1,3", {"line 10 (dimensions x y z, cm): '-1' must be positive"}},
      {10, "cad: 10797.5", {"line 11 (CAD model id): '10797.5' is not an unsigned integer"}},
      {10, "cad: -4", {"line 11 (CAD model id): '-4' is not an unsigned integer"}},
      {11, "part: 99999999999", {"line 12 (part id): out of range"}},
      {12, "focal_x: 0", {"line 13 (focal length fx, pixels): '0' must be positive"}},
      {13, "focal_y: nan", {"line 14 (focal length fy, pixels): no number in 'focal_y: nan'"}},
  };
  for (const Case& c : cases) {
    std::vector<std::string> lines = info_lines();
    lines[c.line] = c.text;
    EXPECT_TRUE(throws_bad_input_with([&] { hoifit::parse_3d_info(join_lines(lines), "info.txt"); },
                                      c.parts))
        << c.text;
  }
  EXPECT_TRUE(throws_bad_input_with([] { hoifit::parse_3d_info("a\nb\nc\n", "info.txt"); },
                                    {"info.txt: 3 lines, expected at least 14"}));
  EXPECT_TRUE(throws_bad_input_with([] { hoifit::parse_3d_info("", "info.txt"); },
                                    {"info.txt: 0 lines, expected at least 14"}));
}

// ---------------------------------------------------------------------------------------
// jointstate.txt
// ---------------------------------------------------------------------------------------

TEST(VideoJointstate, OneNumberPerLine) {
  EXPECT_EQ(hoifit::parse_jointstate("0\n2.5\r\n  -3 \n\n+1e1\n", "js.txt"),
            (std::vector<double>{0, 2.5, -3, 10}));
  EXPECT_EQ(hoifit::parse_jointstate("7", "js.txt"), (std::vector<double>{7}));
}

TEST(VideoJointstate, RefusesWhatTheReferenceWouldSilentlySkip) {
  EXPECT_TRUE(throws_bad_input_with([] { hoifit::parse_jointstate("1\nten\n", "js.txt"); },
                                    {"js.txt:line 2: not a number 'ten'"}));
  EXPECT_TRUE(throws_bad_input_with([] { hoifit::parse_jointstate("1 2\n", "js.txt"); },
                                    {"js.txt:line 1: not a number '1 2'"}));
  EXPECT_TRUE(throws_bad_input_with([] { hoifit::parse_jointstate("1\nnan\n", "js.txt"); },
                                    {"js.txt:line 2: not a number 'nan'"}));
  EXPECT_TRUE(throws_bad_input_with([] { hoifit::parse_jointstate("1e999\n", "js.txt"); },
                                    {"js.txt:line 1: non-finite value '1e999'"}));
  EXPECT_TRUE(throws_bad_input_with([] { hoifit::parse_jointstate("\n \n", "js.txt"); },
                                    {"js.txt: no values"}));
}

// ---------------------------------------------------------------------------------------
// Images and masks
// ---------------------------------------------------------------------------------------

TEST(VideoImages, SizeFromTheHeaderAndFullReads) {
  TempDir dir;
  const fs::path jpg = dir.path() / "frame.jpg";
  write_frame(jpg, 40, 30);
  const hoifit::ImageSize size = hoifit::read_image_size(jpg);
  EXPECT_EQ(size.width, 40);
  EXPECT_EQ(size.height, 30);
  EXPECT_EQ(size.channels, 3);
  const hoifit::RgbImage frame = hoifit::read_rgb_image(jpg);
  ASSERT_EQ(frame.rgb.size(), 40u * 30u * 3u);
  EXPECT_NEAR(frame.rgb[(10 * 40 + 20) * 3 + 0], 255 * 20 / 40, 8);  // lossy JPEG
  EXPECT_NEAR(frame.rgb[(10 * 40 + 20) * 3 + 1], 255 * 10 / 30, 8);

  // A grey PNG is read exactly and replicated to RGB.
  const fs::path png = dir.path() / "grey.png";
  write_image(png, 3, 2, 1, {0, 10, 20, 30, 40, 50});
  const hoifit::RgbImage grey = hoifit::read_rgb_image(png);
  EXPECT_EQ(grey.rgb, (std::vector<std::uint8_t>{0, 0, 0, 10, 10, 10, 20, 20, 20, 30, 30, 30, 40,
                                                 40, 40, 50, 50, 50}));

  const hoifit::Mask mask = hoifit::read_mask(png);
  EXPECT_EQ(mask.width, 3);
  EXPECT_EQ(mask.height, 2);
  EXPECT_EQ(mask.values, (std::vector<float>{0, 1, 1, 1, 1, 1}));

  hoifit::write_file_atomic(dir.path() / "bad.jpg", "not a jpeg");
  EXPECT_TRUE(throws_bad_input_with([&] { hoifit::read_image_size(dir.path() / "bad.jpg"); },
                                    {(dir.path() / "bad.jpg").string() + ": cannot open image ("}));
  EXPECT_TRUE(throws_bad_input_with([&] { hoifit::read_rgb_image(dir.path() / "none.png"); },
                                    {"none.png: cannot open image ("}));
}

TEST(VideoImages, NpyMasks) {
  TempDir dir;
  const fs::path path = dir.path() / "m.npy";
  const std::uint8_t values[6] = {0, 3, 255, 0, 1, 0};  // nonzero is in the mask
  hoifit::write_npy(path, {2, 3, 1}, values);
  const hoifit::Mask mask = hoifit::read_mask(path);
  EXPECT_EQ(mask.width, 3);
  EXPECT_EQ(mask.height, 2);
  EXPECT_EQ(mask.values, (std::vector<float>{0, 1, 1, 0, 1, 0}));

  const float floats[4] = {0, 1, 1, 0};
  hoifit::write_npy(path, {2, 2}, floats);
  EXPECT_TRUE(
      throws_bad_input_with([&] { hoifit::read_mask(path); },
                            {path.string() + ": mask dtype float32, expected bool or uint8"}));
  hoifit::write_npy(path, {1, 2, 3}, values);
  EXPECT_TRUE(throws_bad_input_with([&] { hoifit::read_mask(path); },
                                    {path.string() + ": expected shape (*, *), found (1, 2, 3)"}));
}

// ---------------------------------------------------------------------------------------
// Whole folders
// ---------------------------------------------------------------------------------------

TEST(VideoLoad, ReadsBackAFolderWrittenHere) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "dishwasher" / "b001-0001";
  write_video(dir);
  const Video v = hoifit::load_video(dir);
  EXPECT_TRUE(v.problems.empty()) << problems_text(v);
  EXPECT_TRUE(v.usable());
  EXPECT_EQ(v.name, "b001-0001");
  EXPECT_EQ(v.category, "dishwasher");
  EXPECT_EQ(v.body.vertex_count, 10u);
  EXPECT_EQ(v.body.right_palm, 7u);
  EXPECT_DOUBLE_EQ(v.body.reference_height, 1.75);
  ASSERT_EQ(v.frame_count(), 3u);
  EXPECT_EQ(v.width, 64);
  EXPECT_EQ(v.height, 36);
  EXPECT_EQ(v.frames[1].image, dir / "frames" / "images-0002.jpg");
  EXPECT_EQ(v.frames[1].mask, dir / "gt_mask" / "0002_object_mask.npy");
  EXPECT_EQ(v.frames[2].vertices_2d, dir / "smplv2d" / "0003.npy");
  EXPECT_EQ(v.frames[2].mesh, dir / "smplmesh" / "0003.obj");
  EXPECT_EQ(v.frames[0].joints, dir / "joints3d" / "0001.npy");

  EXPECT_EQ(v.mask_size, 16);
  ASSERT_EQ(v.masks.size(), 3u);
  for (int t = 0; t < 3; ++t) {
    const std::vector<std::uint8_t> expected = mask_pixels(16, t);
    ASSERT_EQ(v.masks[t].size(), expected.size());
    for (std::size_t i = 0; i < expected.size(); ++i) ASSERT_EQ(v.masks[t][i], float(expected[i]));
  }

  ASSERT_EQ(v.humans.size(), 3u);
  EXPECT_EQ(v.human_frame_count(), 3u);
  for (int t = 0; t < 3; ++t) {
    ASSERT_TRUE(v.humans[t].has_value());
    const hoifit::HumanFrame& h = *v.humans[t];
    ASSERT_EQ(h.vertices_2d.size(), 10u);
    EXPECT_EQ(h.vertices_2d[4], (std::array<float, 2>{float(100 * t + 4), 2.0f}));
    ASSERT_EQ(h.mesh_vertices.size(), 10u);
    EXPECT_EQ(h.mesh_vertices[3], (std::array<float, 3>{0.3f, float(t), 1.0f}));
    ASSERT_EQ(h.joints.size(), 49u);
    EXPECT_EQ(h.joints[33], (std::array<float, 3>{33.0f, float(t), -33.0f}));
  }
  EXPECT_EQ(v.body_triangles.size(), 2u);

  ASSERT_TRUE(v.annotation.has_value());
  EXPECT_EQ(v.annotation->cad_model_id, "10797");
  ASSERT_TRUE(v.focal().has_value());
  EXPECT_EQ(*v.focal(), (std::array<double, 2>{983, 983}));
  ASSERT_TRUE(v.part_motion.has_value());
  EXPECT_EQ(*v.part_motion, (std::vector<double>{0, 10, 20}));
}

TEST(VideoLoad, SmplSizedFramesAndBodiesWithoutBodyJson) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "refrigerator" / "b005-0002";
  write_video(dir,
              {.frames = 2, .width = 1280, .height = 720, .mask_size = 256, .body_json = false});
  const Video v = hoifit::load_video(dir);
  EXPECT_TRUE(v.problems.empty()) << problems_text(v);
  EXPECT_EQ(v.body.source, "SMPL defaults");
  EXPECT_EQ(v.width, 1280);
  EXPECT_EQ(v.height, 720);
  EXPECT_EQ(v.mask_size, 256);
  ASSERT_EQ(v.human_frame_count(), 2u);
  EXPECT_EQ(v.humans[1]->vertices_2d.size(), 6890u);
  EXPECT_EQ(v.humans[1]->vertices_2d[5466], (std::array<float, 2>{100.0f + 5466, 2733.0f}));
  EXPECT_EQ(v.humans[1]->mesh_vertices.size(), 6890u);
}

TEST(VideoLoad, PathsWithSpacesAndNonAsciiNames) {
  TempDir tmp;
  const fs::path dir =
      tmp.path() / "my data (copy)" / "storage_prismatic" / fs::path(u8"b108 vidéo ü 开 01");
  write_video(dir);
  const Video v = hoifit::load_video(dir);
  EXPECT_TRUE(v.problems.empty()) << problems_text(v);
  EXPECT_EQ(v.name, "b108 vidéo ü 开 01");
  EXPECT_EQ(v.category, "storage_prismatic");
  EXPECT_EQ(v.human_frame_count(), 3u);
  // Errors name such paths too.
  fs::remove(dir / "smplv2d" / "0002.npy");
  hoifit::write_file_atomic(dir / "smplv2d" / "0002.npy", "junk");
  EXPECT_TRUE(
      throws_bad_input_with([&] { hoifit::load_video(dir); },
                            {(dir / "smplv2d" / "0002.npy").string() + ": not a .npy file"}));
}

TEST(VideoLoad, CategoryFromTheFolderOrTheNamePrefix) {
  TempDir tmp;
  write_video(tmp.path() / "videos" / "b108-0003");
  EXPECT_EQ(hoifit::load_video(tmp.path() / "videos" / "b108-0003").category, "storage_prismatic");

  // A trailing slash does not change the name.
  write_video(tmp.path() / "laptop" / "b001-0004");
  const Video conflict = hoifit::load_video(tmp.path() / "laptop" / "b001-0004/");
  EXPECT_EQ(conflict.name, "b001-0004");
  EXPECT_EQ(conflict.category, "laptop");
  EXPECT_TRUE(has_problem(conflict, Severity::Warning,
                          {"the folder laptop/ says category laptop but the video name's prefix "
                           "says dishwasher; using laptop"}));
  EXPECT_TRUE(conflict.usable());

  write_video(tmp.path() / "mine" / "kitchen");
  const Video unknown = hoifit::load_video(tmp.path() / "mine" / "kitchen");
  EXPECT_EQ(unknown.category, "");
  EXPECT_TRUE(has_problem(unknown, Severity::Warning, {"unknown category"}));

  EXPECT_EQ(hoifit::category_from_video_name("b009-0100"), "oven");
  EXPECT_EQ(hoifit::category_from_video_name("b00"), "");
  EXPECT_TRUE(hoifit::is_known_category("washingmachine"));
  EXPECT_FALSE(hoifit::is_known_category("storage"));
}

TEST(VideoLoad, A147ValueJointsFileMeansNoHuman) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "oven" / "b009-0001";
  write_video(dir);
  // Frame 2: the reference's marker, 147 values in one row (its test: shape[0] == 147);
  // frame 3: 147 values as 147 x 1.
  const std::vector<double> j = joints(0);
  hoifit::write_npy(dir / "joints3d" / "0002.npy", {147}, j.data());
  hoifit::write_npy(dir / "joints3d" / "0003.npy", {147, 1}, j.data());
  // The body files of frames without a human are not read: these would be errors.
  hoifit::write_file_atomic(dir / "smplv2d" / "0002.npy", "junk");
  hoifit::write_file_atomic(dir / "smplmesh" / "0003.obj", "junk");
  const Video v = hoifit::load_video(dir);
  EXPECT_TRUE(v.problems.empty()) << problems_text(v);
  EXPECT_EQ(v.human_frame_count(), 1u);
  EXPECT_TRUE(v.humans[0].has_value());
  EXPECT_FALSE(v.humans[1].has_value());
  EXPECT_FALSE(v.humans[2].has_value());

  // The same 147 values in another shape (3 x 49, transposed joints) are not the marker but
  // a file of the wrong shape: an error naming it, not a silently missing person.
  hoifit::write_npy(dir / "joints3d" / "0003.npy", {3, 49}, j.data());
  const Video w = load_collecting(dir);
  EXPECT_TRUE(has_problem(w, Severity::Error,
                          {"joints3d/0003.npy", "expected shape (49, 3)", "found (3, 49)"}));
}

TEST(VideoLoad, HiddenFilesAreNotFrames) {
  // macOS's AppleDouble files ("._name") beside every file of a copied dataset.
  TempDir tmp;
  const fs::path dir = tmp.path() / "oven" / "b009-0001";
  write_video(dir);
  const std::size_t frames = hoifit::load_video(dir).frame_count();
  for (const char* f : {"frames/._0000.jpg", "gt_mask/._0000_object_mask.npy", "smplv2d/._0000.npy",
                        "smplmesh/._0000.obj", "joints3d/._0000.npy"}) {
    hoifit::write_file_atomic(dir / f, "AppleDouble");
  }
  const Video v = hoifit::load_video(dir);
  EXPECT_TRUE(v.problems.empty()) << problems_text(v);
  EXPECT_EQ(v.frame_count(), frames);
}

TEST(VideoLoad, BodyFilesMayLeaveFramesOut) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "trashcan" / "b006-0001";
  write_video(dir);
  // No detection in frame 2: no files at all; the others are matched by frame number.
  for (const char* f : {"joints3d/0002.npy", "smplv2d/0002.npy", "smplmesh/0002.obj"}) {
    fs::remove(dir / f);
  }
  const Video v = hoifit::load_video(dir);
  EXPECT_TRUE(v.problems.empty()) << problems_text(v);
  EXPECT_TRUE(v.humans[0].has_value());
  EXPECT_FALSE(v.humans[1].has_value());
  ASSERT_TRUE(v.humans[2].has_value());
  EXPECT_EQ(v.frames[2].vertices_2d, dir / "smplv2d" / "0003.npy");
  EXPECT_EQ(v.humans[2]->joints[1][1], 2.0f);  // frame 3's own joints
}

TEST(VideoLoad, WithoutJoints3dNoFrameHasAHuman) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "microwave" / "b004-0001";
  write_video(dir);
  fs::remove_all(dir / "joints3d");
  const Video v = hoifit::load_video(dir);
  EXPECT_TRUE(v.usable());
  EXPECT_EQ(v.human_frame_count(), 0u);
  EXPECT_TRUE(
      has_problem(v, Severity::Warning, {"joints3d: no such directory; no frame has a human"}));
}

TEST(VideoLoad, GroundTruthIsOptional) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "laptop" / "b003-0001";
  write_video(dir, {.ground_truth = false});
  const Video v = hoifit::load_video(dir);
  EXPECT_TRUE(v.problems.empty()) << problems_text(v);
  EXPECT_FALSE(v.annotation.has_value());
  EXPECT_FALSE(v.part_motion.has_value());
  EXPECT_FALSE(v.focal().has_value());

  // Half of it is a warning; so are fx != fy.
  std::vector<std::string> lines = info_lines();
  lines[13] = "focal_y: 990";
  hoifit::write_file_atomic(dir / "3d_info.txt", join_lines(lines));
  const Video half = hoifit::load_video(dir);
  EXPECT_TRUE(half.usable());
  EXPECT_TRUE(has_problem(half, Severity::Warning,
                          {"jointstate.txt: missing although 3d_info.txt exists"}));
  EXPECT_TRUE(
      has_problem(half, Severity::Warning, {"3d_info.txt: focal lengths differ (fx 983, fy 990)"}));
}

TEST(VideoLoad, PngMasks) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "dishwasher" / "b001-0002";
  write_video(dir);
  for (int t = 0; t < 3; ++t) {
    const std::string n = frame_name(t);
    fs::remove(dir / "gt_mask" / (n + "_object_mask.npy"));
    std::vector<std::uint8_t> pixels = mask_pixels(16, t);
    for (std::uint8_t& p : pixels) p *= 255;
    write_image(dir / "gt_mask" / (n + ".png"), 16, 16, 1, pixels);
  }
  const Video v = hoifit::load_video(dir);
  EXPECT_TRUE(v.problems.empty()) << problems_text(v);
  EXPECT_EQ(v.mask_size, 16);
  EXPECT_EQ(v.masks[2][std::size_t(5 * 16 + 4)], 1.0f);
  EXPECT_EQ(v.masks[2][0], 0.0f);
}

TEST(VideoLoad, FrameNumbersOutOfStepAreAWarning) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "dishwasher" / "b001-0003";
  write_video(dir);
  // smplv2d numbered from 0 (a constant offset) is fine ...
  for (int t = 0; t < 3; ++t) {
    fs::rename(dir / "smplv2d" / (frame_name(t) + ".npy"),
               dir / "smplv2d" / (std::to_string(t) + ".npy"));
  }
  const Video offset = hoifit::load_video(dir);
  EXPECT_TRUE(offset.problems.empty()) << problems_text(offset);
  // ... but numbers that break the offset are reported with the first pair that does.
  fs::rename(dir / "smplmesh" / "0002.obj", dir / "smplmesh" / "0005.obj");
  const Video v = hoifit::load_video(dir);
  EXPECT_TRUE(v.usable());
  EXPECT_TRUE(has_problem(v, Severity::Warning,
                          {"smplmesh/0003.obj: matched by order to images-0002.jpg, but its frame "
                           "number 3 is not 2+0"}));
}

// Each broken folder: the first error throws naming the file and the problem, and when
// collecting it is among the problems and the video is unusable.
TEST(VideoBroken, EachErrorNamesTheFileAndTheProblem) {
  struct Case {
    const char* what;
    std::function<void(const fs::path&)> breakit;
    std::vector<std::string> parts;
  };
  auto truncate = [](const fs::path& path) {
    std::string bytes = hoifit::read_file(path);
    bytes.resize(bytes.size() - 5);
    hoifit::write_file_atomic(path, bytes);
  };
  const std::vector<Case> cases = {
      {"3d_info.txt with 3 lines",
       [](const fs::path& d) { hoifit::write_file_atomic(d / "3d_info.txt", "a\nb\nc\n"); },
       {"3d_info.txt: 3 lines, expected at least 14"}},
      {"a non-numeric field",
       [](const fs::path& d) {
         std::vector<std::string> lines = info_lines();
         lines[5] = "rot_gamma: none";
         hoifit::write_file_atomic(d / "3d_info.txt", join_lines(lines));
       },
       {"3d_info.txt:line 6 (roll, radians): no number in 'rot_gamma: none'"}},
      {"a jointstate line that is not a number",
       [](const fs::path& d) { hoifit::write_file_atomic(d / "jointstate.txt", "0\nten\n20\n"); },
       {"jointstate.txt:line 2: not a number 'ten'"}},
      {"jointstate with a value too few",
       [](const fs::path& d) { hoifit::write_file_atomic(d / "jointstate.txt", "0\n10\n"); },
       {"jointstate.txt: 2 values for 3 frames"}},
      {"masks of different sizes",
       [](const fs::path& d) {
         hoifit::write_npy(d / "gt_mask" / "0002_object_mask.npy", {20, 20},
                           mask_pixels(20, 1).data());
       },
       {"gt_mask/0002_object_mask.npy: mask 20x20 differs from 0001_object_mask.npy's 16x16"}},
      {"a mask that is not square",
       [](const fs::path& d) {
         hoifit::write_npy(d / "gt_mask" / "0003_object_mask.npy", {16, 12},
                           mask_pixels(16, 1).data());
       },
       {"gt_mask/0003_object_mask.npy: mask 12x16 is not square"}},
      {"a float mask",
       [](const fs::path& d) {
         const std::vector<float> m(256, 1.0f);
         hoifit::write_npy(d / "gt_mask" / "0002_object_mask.npy", {16, 16}, m.data());
       },
       {"gt_mask/0002_object_mask.npy: mask dtype float32, expected bool or uint8"}},
      {"a truncated mask .npy",
       [&](const fs::path& d) { truncate(d / "gt_mask" / "0002_object_mask.npy"); },
       {"gt_mask/0002_object_mask.npy: truncated"}},
      {"smplv2d with the wrong shape",
       [](const fs::path& d) {
         const std::vector<float> v(30, 1.0f);
         hoifit::write_npy(d / "smplv2d" / "0002.npy", {10, 3}, v.data());
       },
       {"smplv2d/0002.npy: expected shape (10, 2), found (10, 3)"}},
      {"NaN in smplv2d",
       [](const fs::path& d) {
         std::vector<float> v = vertices_2d(10, 1);
         v[7] = std::numeric_limits<float>::quiet_NaN();
         hoifit::write_npy(d / "smplv2d" / "0002.npy", {10, 2}, v.data());
       },
       {"smplv2d/0002.npy: non-finite value at index 7"}},
      {"a truncated smplv2d .npy",
       [&](const fs::path& d) { truncate(d / "smplv2d" / "0003.npy"); },
       {"smplv2d/0003.npy: truncated"}},
      {"joints3d of another size",
       [](const fs::path& d) {
         const std::vector<double> j(48 * 3, 0.0);
         hoifit::write_npy(d / "joints3d" / "0002.npy", {48, 3}, j.data());
       },
       {"joints3d/0002.npy: expected shape (49, 3), found (48, 3)"}},
      {"infinite joints",
       [](const fs::path& d) {
         std::vector<double> j = joints(1);
         j[5] = std::numeric_limits<double>::infinity();
         hoifit::write_npy(d / "joints3d" / "0002.npy", {49, 3}, j.data());
       },
       {"joints3d/0002.npy: non-finite value at index 5"}},
      {"a body mesh with too few vertices",
       [](const fs::path& d) { hoifit::write_obj(d / "smplmesh" / "0002.obj", body_mesh(9, 1)); },
       {"smplmesh/0002.obj: 9 vertices, expected 10 (the body layout's vertex_count)"}},
      {"a human frame without smplv2d",
       [](const fs::path& d) { fs::remove(d / "smplv2d" / "0002.npy"); },
       {"frames/images-0002.jpg: 0002.npy in joints3d/ has a human, but smplv2d/ has no file "
        "for this frame"}},
      {"no smplmesh folder",
       [](const fs::path& d) { fs::remove_all(d / "smplmesh"); },
       {"smplmesh: no such directory"}},
      {"no frames folder",
       [](const fs::path& d) { fs::remove_all(d / "frames"); },
       {"frames: no such directory"}},
      {"an empty frames folder",
       [](const fs::path& d) {
         fs::remove_all(d / "frames");
         fs::create_directory(d / "frames");
       },
       {"frames: no .jpg frames"}},
      {"frames of different sizes",
       [](const fs::path& d) { write_frame(d / "frames" / "images-0003.jpg", 32, 18); },
       {"frames/images-0003.jpg: size 32x18 differs from images-0001.jpg's 64x36"}},
      {"a frame that is no image",
       [](const fs::path& d) {
         hoifit::write_file_atomic(d / "frames" / "images-0002.jpg", "junk");
       },
       {"frames/images-0002.jpg: cannot open image ("}},
      {"no gt_mask folder",
       [](const fs::path& d) { fs::remove_all(d / "gt_mask"); },
       {"gt_mask: no such directory"}},
      {"a mask missing",
       [](const fs::path& d) { fs::remove(d / "gt_mask" / "0002_object_mask.npy"); },
       {"gt_mask: 2 files for 3 frames; no file for frames images-0002.jpg"}},
      {"a mask too many",
       [](const fs::path& d) {
         fs::copy_file(d / "gt_mask" / "0001_object_mask.npy",
                       d / "gt_mask" / "0009_object_mask.npy");
       },
       {"gt_mask: 4 files for 3 frames; no frame numbered like 0009_object_mask.npy"}},
      {"a joints file too many",
       [](const fs::path& d) {
         fs::copy_file(d / "joints3d" / "0001.npy", d / "joints3d" / "0000.npy");
       },
       {"joints3d: 4 files for 3 frames; no frame numbered like 0000.npy"}},
      {"mismatched counts without frame numbers",
       [](const fs::path& d) {
         fs::remove(d / "gt_mask" / "0003_object_mask.npy");
         fs::rename(d / "gt_mask" / "0001_object_mask.npy", d / "gt_mask" / "a_object_mask.npy");
       },
       {"gt_mask: 2 files for 3 frames; their names do not all carry distinct frame numbers"}},
      {"a broken body.json",
       [](const fs::path& d) { hoifit::write_file_atomic(d / "body.json", R"({"vertices": 10})"); },
       {"body.json: unknown key \"vertices\""}},
  };
  TempDir tmp;
  int index = 0;
  for (const Case& c : cases) {
    const fs::path dir = tmp.path() / "dishwasher" / ("b001-" + std::to_string(index++));
    write_video(dir);
    c.breakit(dir);
    EXPECT_TRUE(throws_bad_input_with([&] { hoifit::load_video(dir); }, c.parts)) << c.what;
    const Video v = load_collecting(dir);
    EXPECT_FALSE(v.usable()) << c.what;
    EXPECT_TRUE(has_problem(v, Severity::Error, c.parts)) << c.what;
  }
}

TEST(VideoBroken, CollectingFindsEveryProblemAtOnce) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "dishwasher" / "b001-0001";
  write_video(dir);
  hoifit::write_file_atomic(dir / "3d_info.txt", "a\nb\nc\n");
  hoifit::write_npy(dir / "gt_mask" / "0002_object_mask.npy", {8, 8}, mask_pixels(8, 0).data());
  const std::vector<float> wrong(30, 0.0f);
  hoifit::write_npy(dir / "smplv2d" / "0001.npy", {10, 3}, wrong.data());
  hoifit::write_obj(dir / "smplmesh" / "0003.obj", body_mesh(9, 2));
  const Video v = load_collecting(dir);
  EXPECT_FALSE(v.usable());
  EXPECT_EQ(v.problems.size(), 4u) << problems_text(v);
  EXPECT_TRUE(has_problem(v, Severity::Error, {"3d_info.txt: 3 lines"}));
  EXPECT_TRUE(has_problem(v, Severity::Error, {"0002_object_mask.npy: mask 8x8 differs"}));
  EXPECT_TRUE(has_problem(v, Severity::Error, {"smplv2d/0001.npy: expected shape"}));
  EXPECT_TRUE(has_problem(v, Severity::Error, {"smplmesh/0003.obj: 9 vertices, expected 10"}));
  // What could be read is there; what could not is left empty.
  EXPECT_EQ(v.frame_count(), 3u);
  EXPECT_FALSE(v.annotation.has_value());
  EXPECT_TRUE(v.masks[1].empty());
  EXPECT_FALSE(v.masks[2].empty());
  EXPECT_FALSE(v.humans[0].has_value());
  EXPECT_TRUE(v.humans[1].has_value());
  EXPECT_FALSE(v.humans[2].has_value());

  EXPECT_TRUE(throws_bad_input_with([&] { hoifit::load_video(tmp.path() / "none"); },
                                    {"none: no such directory"}));
}

// ---------------------------------------------------------------------------------------
// hoifit inspect
// ---------------------------------------------------------------------------------------

namespace {

struct RunResult {
  int status = -1;
  std::string output;
};

// Runs the hoifit binary with `args` (each single-quoted), capturing stdout and stderr.
RunResult run_hoifit(const std::vector<std::string>& args) {
  std::string command = "'" HOIFIT_BINARY "'";
  for (const std::string& a : args) command += " '" + a + "'";
  command += " 2>&1";
  RunResult result;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) throw std::runtime_error("popen failed");
  char buffer[4096];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) result.output.append(buffer, n);
  const int status = ::pclose(pipe);
  result.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

// A one-part-plus-base CAD model in the processed layout: two triangles each.
void write_cad_model(const fs::path& dir) {
  fs::create_directories(dir / "final");
  hoifit::ObjMesh part;
  part.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  part.triangles = {{0, 1, 2}};
  hoifit::write_obj(dir / "final" / "0_rescaled_sapien.obj", part);
  part.positions = {{0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
  hoifit::write_obj(dir / "final" / "1_rescaled_sapien.obj", part);
  hoifit::write_file_atomic(dir / "motion.json", R"({"0": {
    "axis": {"origin": [0, 0, 0], "direction": [0, 1, 0]},
    "type": "revolute", "limit": {"a": 0, "b": 90}, "contact": [1]}})");
}

}  // namespace

TEST(VideoInspect, ReportsAndExitStatus) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "dishwasher" / "b001-0001";
  write_video(dir);
  hoifit::write_npy(dir / "joints3d" / "0002.npy", {147}, joints(0).data());

  RunResult r = run_hoifit({"inspect", dir.string()});
  EXPECT_EQ(r.status, 0) << r.output;
  for (const char* part : {"category      dishwasher", "frames        3, 64x36",
                           "masks         3 of 16x16 (frame square 64 = 4 x 16)",
                           "humans        2 of 3 frames; none in frames 2",
                           "focal         983 x 983 px", "CAD model 10797, part 1",
                           "part motion: 3 values from 0 to 20", "problems      none", "usable",
                           "window        inferred ",
                           "ground truth 0-2 (jointstate.txt, the reference's rule); overlap "}) {
    EXPECT_NE(r.output.find(part), std::string::npos) << part << "\n" << r.output;
  }

  // --cad: the category's models, and the ground-truth model missing from them.
  const fs::path cad = tmp.path() / "cad";
  write_cad_model(cad / "dishwasher" / "12085");
  r = run_hoifit({"inspect", dir.string(), "--cad", cad.string()});
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("12085: 6 vertices, 2 triangles, 1 movable (revolute)"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("warning: " + (cad / "dishwasher").string() +
                          ": the ground-truth CAD model 10797 (3d_info.txt) is not here"),
            std::string::npos)
      << r.output;
  write_cad_model(cad / "dishwasher" / "10797");
  r = run_hoifit({"inspect", dir.string(), "--cad", cad.string()});
  EXPECT_NE(r.output.find("the ground-truth part 1 is not one of its 1 movable parts"),
            std::string::npos)
      << r.output;

  // A broken folder: every problem, exit status 2.
  fs::remove(dir / "gt_mask" / "0003_object_mask.npy");
  hoifit::write_file_atomic(dir / "jointstate.txt", "0\n");
  r = run_hoifit({"inspect", dir.string()});
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("problems      2 errors, 0 warnings"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("error: " + (dir / "gt_mask").string() + ": 2 files for 3 frames"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("jointstate.txt: 1 value for 3 frames"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("not usable"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("window "), std::string::npos) << r.output;  // only when usable

  r = run_hoifit({"inspect"});
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("expected one VIDEO_DIR"), std::string::npos) << r.output;
}
