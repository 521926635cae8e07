// The OBJ reader and writer: face forms, polygons, relative indices, ignored statements,
// CRLF, write/read round trips, and broken files, each of which must give a one-line
// Error naming the file, the line and the reason.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/obj.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using hoifit::ObjMesh;
using Triangles = std::vector<std::array<std::uint32_t, 3>>;

namespace {

using hoifit::test::throws_with;
using TempDir = hoifit::test::TaggedTempDir<"hoifit_obj">;  // /tmp/hoifit_obj_XXXXXX

ObjMesh parse(std::string_view text) { return hoifit::parse_obj(text, "m.obj"); }

// Four vertices of a unit square followed by `faces`.
std::string square(std::string_view faces) {
  return "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n" + std::string(faces);
}

}  // namespace

TEST(ObjRead, TrianglesAndPositions) {
  const ObjMesh m = parse("v 0.5 -1 2e3\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  ASSERT_EQ(m.positions.size(), 3u);
  EXPECT_EQ(m.positions[0], (std::array<float, 3>{0.5f, -1.0f, 2000.0f}));
  EXPECT_EQ(m.triangles, (Triangles{{0, 1, 2}}));
}

TEST(ObjRead, QuadsAndPolygonsAreFanTriangulated) {
  EXPECT_EQ(parse(square("f 1 2 3 4\n")).triangles, (Triangles{{0, 1, 2}, {0, 2, 3}}));
  const ObjMesh pentagon = parse(square("v 0.5 2 0\nf 1 2 3 5 4\n"));
  EXPECT_EQ(pentagon.triangles, (Triangles{{0, 1, 2}, {0, 2, 4}, {0, 4, 3}}));
}

TEST(ObjRead, NegativeIndicesAreRelative) {
  // -1 is the last vertex read so far, so the same face line means different vertices.
  const ObjMesh m = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 1 1 0\nf -3 -2 -1\n");
  EXPECT_EQ(m.triangles, (Triangles{{0, 1, 2}, {1, 2, 3}}));
}

TEST(ObjRead, TextureAndNormalForms) {
  const std::string prefix = square("vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n");
  for (const char* face :
       {"f 1/1 2/2 3/3\n", "f 1//1 2//1 3//1\n", "f 1/1/1 2/2/1 3/3/1\n", "f 1/-3/-1 2/2 3//1\n"}) {
    SCOPED_TRACE(face);
    EXPECT_EQ(parse(prefix + face).triangles, (Triangles{{0, 1, 2}}));
  }
}

TEST(ObjRead, IgnoredStatementsCrlfCommentsAndColors) {
  const std::string text =
      "# exported by a tool\r\n"
      "mtllib scene.mtl\r\n"
      "o object\r\n"
      "\r\n"
      "v 0 0 0 0.1 0.2 0.3\r\n"  // r g b
      "v +1 0 0 1\r\n"           // w, and a leading '+'
      "  v\t0 1 0   # trailing comment\r\n"
      "vn 0 0 1\r\n"
      "g group\r\n"
      "usemtl wood\r\n"
      "s off\r\n"
      "l 1 2\r\n"
      "f 1 2 3\r\n"
      "\r\n";
  const ObjMesh m = parse(text);
  ASSERT_EQ(m.positions.size(), 3u);
  EXPECT_EQ(m.positions[1], (std::array<float, 3>{1, 0, 0}));
  EXPECT_EQ(m.positions[2], (std::array<float, 3>{0, 1, 0}));
  EXPECT_EQ(m.triangles, (Triangles{{0, 1, 2}}));
  // No newline at the end of the last line.
  EXPECT_EQ(parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3").triangles.size(), 1u);
}

TEST(ObjRead, TinyCoordinatesUnderflowToZero) {
  const ObjMesh m = parse("v 1e-50 -1e-60 1e-40\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  EXPECT_EQ(m.positions[0][0], 0.0f);
  EXPECT_EQ(m.positions[0][1], 0.0f);
  EXPECT_TRUE(std::signbit(m.positions[0][1]));
  EXPECT_GT(m.positions[0][2], 0.0f);  // a float32 denormal
}

TEST(ObjRead, PointCloudNeedsOption) {
  const std::string cloud = "v 0 0 0\nv 1 2 3\n";
  EXPECT_TRUE(throws_with([&] { parse(cloud); }, {"m.obj: no faces"}));
  const ObjMesh m = hoifit::parse_obj(cloud, "m.obj", {.require_faces = false});
  EXPECT_EQ(m.positions.size(), 2u);
  EXPECT_TRUE(m.triangles.empty());
}

TEST(ObjBroken, Corpus) {
  struct Case {
    const char* what;
    std::string text;
    std::vector<std::string_view> reasons;
  };
  const std::vector<Case> cases = {
      {"empty file", "", {"m.obj: no vertices"}},
      {"only comments", "# nothing\n\n", {"m.obj: no vertices"}},
      {"index past the vertices",
       square("f 1 2 5\n"),
       {"m.obj:line 5: face index 5 out of range (4 vertices)"}},
      {"index of a later vertex",
       "v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n",
       {"m.obj:line 3: face index 3 out of range (2 vertices)"}},
      {"relative index too far back",
       square("f -1 -2 -5\n"),
       {"m.obj:line 5: face index -5 out of range (4 vertices)"}},
      {"huge index",
       square("f 1 2 99999999999999999999\n"),
       {"m.obj:line 5: face index '99999999999999999999' out of range (4 vertices)"}},
      {"zero index", square("f 0 1 2\n"), {"m.obj:line 5: face index 0 is invalid"}},
      {"NaN vertex", "v 0 0 0\nv nan 0 0\n", {"m.obj:line 2: non-finite coordinate 'nan'"}},
      {"infinite vertex", "v 0 inf 0\n", {"m.obj:line 1: non-finite coordinate 'inf'"}},
      {"overflowing vertex", "v 0 1e39 0\n", {"m.obj:line 1: number '1e39' out of range"}},
      {"garbage coordinate", "v 1 abc 3\n", {"m.obj:line 1: not a number: 'abc'"}},
      {"number with junk", "v 1 2.5x 3\n", {"m.obj:line 1: not a number: '2.5x'"}},
      {"comma decimal", "v 1,5 2 3\n", {"m.obj:line 1: not a number: '1,5'"}},
      {"two coordinates", "v 1 2\n", {"m.obj:line 1: vertex with 2 values (expected 3 to 7)"}},
      {"too many values", "v 1 2 3 4 5 6 7 8\n", {"vertex with 8 values (expected 3 to 7)"}},
      {"garbage face index", square("f 1 2 x\n"), {"m.obj:line 5: bad face vertex 'x'"}},
      {"face with two vertices",
       square("f 1 2\n"),
       {"m.obj:line 5: face with 2 vertices (need at least 3)"}},
      {"empty face", square("f\n"), {"m.obj:line 5: face with 0 vertices"}},
      {"dangling slash", square("f 1/ 2/ 3/\n"), {"m.obj:line 5: bad face vertex '1/'"}},
      {"empty normal", square("f 1// 2// 3//\n"), {"bad face vertex '1//'"}},
      {"zero texture index", square("f 1/0 2/1 3/1\n"), {"bad face vertex '1/0'"}},
      {"four parts", square("f 1/1/1/1 2 3\n"), {"bad face vertex '1/1/1/1'"}},
      {"unknown statement", square("vx 1 2 3\n"), {"m.obj:line 5: unknown statement 'vx'"}},
      {"binary junk",
       std::string("v 0 0 0\n\x7f\x45LF\x02\x01", 14),
       {"m.obj:line 2: unknown statement '\\x7fELF\\x02\\x01'"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    EXPECT_TRUE(throws_with([&] { parse(c.text); }, c.reasons));
  }
}

TEST(ObjWrite, RoundTripsFloatsExactly) {
  TempDir dir;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> coord(-2.0f, 2.0f);
  ObjMesh mesh;
  for (int i = 0; i < 6890; ++i) mesh.positions.push_back({coord(rng), coord(rng), coord(rng)});
  mesh.positions.push_back({1e-40f, -3.4e38f, 0.1f});
  for (std::uint32_t i = 0; i + 2 < mesh.positions.size(); i += 3) {
    mesh.triangles.push_back({i, i + 1, i + 2});
  }
  const fs::path path = dir.path() / "mesh.obj";
  hoifit::write_obj(path, mesh);
  const ObjMesh back = hoifit::read_obj(path);
  EXPECT_EQ(back.positions, mesh.positions);
  EXPECT_EQ(back.triangles, mesh.triangles);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(ObjWrite, Format) {
  TempDir dir;
  const fs::path path = dir.path() / "tri.obj";
  hoifit::write_obj(path, ObjMesh{{{0.1f, 1, -2.5f}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}}});
  EXPECT_EQ(hoifit::read_file(path), "v 0.100000001 1 -2.5\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
}

TEST(ObjWrite, RefusesInvalidMeshes) {
  TempDir dir;
  const fs::path path = dir.path() / "bad.obj";
  const ObjMesh nan_mesh{{{0, NAN, 0}}, {}};
  EXPECT_TRUE(throws_with([&] { hoifit::write_obj(path, nan_mesh); },
                          {path.string(), "non-finite vertex 0"}));
  try {
    hoifit::write_obj(path, nan_mesh);
  } catch (const hoifit::Error& e) {
    EXPECT_EQ(e.kind(), hoifit::ErrorKind::Internal);  // a caller's bug, not bad input
  }
  const ObjMesh bad_index{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 3}}};
  EXPECT_TRUE(throws_with([&] { hoifit::write_obj(path, bad_index); },
                          {path.string(), "triangle 0 uses vertex 3 of 3"}));
  EXPECT_FALSE(fs::exists(path));
}

TEST(ObjRead, MissingFile) {
  TempDir dir;
  const fs::path path = dir.path() / "none.obj";
  EXPECT_TRUE(throws_with([&] { hoifit::read_obj(path); }, {path.string(), "no such file"}));
}
