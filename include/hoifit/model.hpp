// hoifit: the articulated object model (a processed PartNet-Mobility CAD model).
//
// Frames: models are stored in the canonical CAD frame (centred, inside the unit cube, up
// +y, front +z). Everything posed is in the OpenCV camera frame (x right, y down, z
// forward, cm); CAD coordinates enter it with y and z negated (see pose.hpp).
//
// Invariants (checked by validate_model; read_cad_model and append_part produce them):
//   - parts are contiguous, in order, and cover all vertices and triangles: parts[0]
//     starts at 0, each part starts where the previous one ends;
//   - movable parts come first, parts[k].joint == k, and the base (joint -1) is last;
//   - every part has at least one vertex and one triangle, and its triangles use only its
//     own vertices (a part moves as a whole);
//   - coordinates are finite, no triangle has zero area, and no two vertices of one part
//     have the same coordinates (welded);
//   - joint origins and limits are finite, axes are unit vectors, lower <= upper;
//   - contact indices are merged-vertex indices below vertices.size() (they may lie on any
//     part, as the reference does not restrict them).
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace hoifit {

enum class JointType { Revolute, Prismatic };

// The joint of a movable part, in the canonical CAD frame.
struct Joint {
  JointType type = JointType::Revolute;
  std::array<double, 3> origin{};       // a point on the axis (model units)
  std::array<double, 3> axis{0, 1, 0};  // unit direction
  double lower = 0.0;                   // limit.a: radians (revolute) or model units (prismatic)
  double upper = 0.0;                   // limit.b, >= lower
};

// One part: a contiguous range of the merged vertices and triangles.
struct Part {
  std::string name;  // the part mesh's file stem, e.g. "0_rescaled_sapien"
  uint32_t vertex_begin = 0, vertex_end = 0;
  uint32_t triangle_begin = 0, triangle_end = 0;
  int joint = -1;  // index into ArticulatedModel::joints; -1 for the base
  // Where a hand usually grabs this part: indices into the merged (welded) vertices.
  std::vector<uint32_t> contacts;
};

struct ArticulatedModel {
  std::string category;  // e.g. "refrigerator"
  std::string id;        // the model folder name (SAPIEN id)
  // All parts merged; duplicate vertices welded within each part (never across parts, which
  // move independently).
  std::vector<std::array<float, 3>> vertices;
  std::vector<std::array<uint32_t, 3>> triangles;
  // Movable parts first, in motion.json order ("0", "1", ...), the base last.
  std::vector<Part> parts;
  std::vector<Joint> joints;  // joints[k] belongs to parts[k]

  size_t movable_count() const { return joints.size(); }
  const Part& base() const { return parts.back(); }
};

// An axis-aligned box; min > max in every coordinate for an empty set of points.
struct Aabb {
  std::array<float, 3> min{};
  std::array<float, 3> max{};
};

// The box of all vertices of the model (the reference measures an object's x, y and z
// extent over all vertices, unposed), or of one part's vertices.
Aabb bounding_box(const ArticulatedModel& model);
Aabb bounding_box(const ArticulatedModel& model, const Part& part);

// Throws Error (BadInput) "<name>: <problem>" for a mesh that must not be posed or
// rendered: no vertices, no triangles, a non-finite coordinate ("vertex 7 has a non-finite
// coordinate"), a triangle index out of range ("triangle 3 uses vertex 12, but there are
// 10 vertices") or a triangle of zero area ("triangle 5 (0-based vertices 1, 2, 3) has zero
// area"; the area is computed in double from the float coordinates, so only exactly
// degenerate triangles are refused, slivers are not). Indices in messages are 0-based.
void validate_mesh(std::span<const std::array<float, 3>> positions,
                   std::span<const std::array<uint32_t, 3>> triangles, std::string_view name);

// Throws Error (BadInput) "<name>: <problem>" unless `model` satisfies every invariant
// listed at the top of this file. Parts are named in messages as part 2 ("2_rescaled_sapien").
void validate_model(const ArticulatedModel& model, std::string_view name);

// Welds vertices with equal coordinates (float ==, so -0 and +0 merge; coordinates must
// be finite): keeps the first occurrence of each position, in input order, rewrites
// `triangles` and returns, for every input vertex, its index in the welded `positions`.
// Vertices no triangle uses are kept (contact vertices may be among them). A triangle
// index out of range is Error (Internal).
std::vector<uint32_t> weld_vertices(std::vector<std::array<float, 3>>& positions,
                                    std::vector<std::array<uint32_t, 3>>& triangles);

// Appends one part to the model: welds `positions`/`triangles` (weld_vertices), appends
// them to the merged arrays and appends the part (and `joint`, if any, which makes it the
// next movable part; without one it is a fixed part, which must be the last: the base).
// Returns, for each of the given positions, its merged vertex index, so that the caller
// can translate contact indices. Checks nothing (validate_model the finished model).
std::vector<uint32_t> append_part(ArticulatedModel& model, std::string name,
                                  std::vector<std::array<float, 3>> positions,
                                  std::vector<std::array<uint32_t, 3>> triangles,
                                  const std::optional<Joint>& joint);

}  // namespace hoifit
