// hoifit: Wavefront OBJ meshes (vertex positions and faces only).
//
// Reading understands `v x y z` (up to four further numbers, e.g. w or an r g b colour, are
// checked and ignored) and `f` with corners written i, i/j, i//k or i/j/k, where i is
// 1-based or negative (relative to the vertices read so far); polygons are triangulated
// as a fan from their first corner. Statements vt, vn, vp, g, o, s, usemtl, mtllib, l and
// p, comments (# to end of line), blank lines and CRLF line ends are accepted and ignored;
// texture and normal indices are checked to be non-zero integers but not resolved. A face
// may only use vertices defined above it. Anything else throws Error (BadInput) with the
// message "<name>:line N: <problem>", or "<name>: <problem>" for the whole file
// ("no vertices", "no faces").
#pragma once
#include <array>
#include <cstdint>
#include <filesystem>
#include <string_view>
#include <vector>

namespace hoifit {

struct ObjMesh {
  std::vector<std::array<float, 3>> positions;          // x, y, z per vertex
  std::vector<std::array<std::uint32_t, 3>> triangles;  // 0-based indices into positions
};

struct ObjReadOptions {
  bool require_faces = true;  // false accepts a point cloud (vertices and no faces)
};

// Parses OBJ text; `name` is used in error messages.
ObjMesh parse_obj(std::string_view text, std::string_view name, const ObjReadOptions& options = {});
// Reads and parses an OBJ file; error messages name `path`.
ObjMesh read_obj(const std::filesystem::path& path, const ObjReadOptions& options = {});

// Writes `v x y z` lines (printf %.9g, which round-trips float) then `f a b c` lines
// (1-based), replacing the file atomically. Throws Error (Internal) for a non-finite
// position or a triangle index out of range.
void write_obj(const std::filesystem::path& path, const ObjMesh& mesh);

}  // namespace hoifit
