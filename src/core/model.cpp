// The articulated model: validation, bounding boxes, welding and assembly of parts.
#include "hoifit/model.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <limits>
#include <unordered_map>

#include "hoifit/error.hpp"

namespace hoifit {

namespace {

using Position = std::array<float, 3>;
using Triangle = std::array<uint32_t, 3>;

std::string part_label(const ArticulatedModel& model, std::size_t index) {
  return "part " + std::to_string(index) + " (\"" + model.parts[index].name + "\")";
}

std::string format_number(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.9g", value);
  return buffer;
}

// Twice the area of a triangle, from float corners evaluated in double.
double twice_area(const Position& a, const Position& b, const Position& c) {
  const double e1[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
  const double e2[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
  const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                       e1[0] * e2[1] - e1[1] * e2[0]};
  return std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
}

// A position as a hash key: the bits of each coordinate, with -0 turned into +0 so that
// the key's equality is float ==.
struct PositionKey {
  std::array<uint32_t, 3> bits;
  explicit PositionKey(const Position& p) {
    for (int i = 0; i < 3; ++i) bits[i] = std::bit_cast<uint32_t>(p[i] == 0.0f ? 0.0f : p[i]);
  }
  bool operator==(const PositionKey&) const = default;
};

struct PositionKeyHash {
  std::size_t operator()(const PositionKey& key) const {
    uint64_t h = 0xcbf29ce484222325ull;
    for (const uint32_t b : key.bits) h = (h ^ b) * 0x100000001b3ull;
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};

// Where the mesh checked by check_mesh lies: a mesh of its own (validate_mesh) or one part
// of the merged model, whose vertices are merged vertices first_vertex.. and whose triangles
// are merged triangles first_triangle.. (messages use merged indices).
struct MeshPlace {
  bool is_part = false;
  uint32_t first_vertex = 0;
  uint32_t first_triangle = 0;
};

void check_mesh(std::span<const Position> positions, std::span<const Triangle> triangles,
                const MeshPlace& place, const std::string& name) {
  const uint32_t first_vertex = place.first_vertex;
  if (positions.empty()) throw bad_input(name + ": no vertices");
  if (triangles.empty()) throw bad_input(name + ": no triangles");
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const Position& p = positions[i];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
      throw bad_input(name + ": vertex " + std::to_string(first_vertex + i) +
                      " has a non-finite coordinate");
    }
  }
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const Triangle& tri = triangles[t];
    for (const uint32_t v : tri) {
      if (v < first_vertex || v - first_vertex >= positions.size()) {
        const std::string range =
            place.is_part ? "the part has vertices " + std::to_string(first_vertex) + " to " +
                                std::to_string(first_vertex + positions.size() - 1)
                          : "there are " + std::to_string(positions.size()) + " vertices";
        throw bad_input(name + ": triangle " + std::to_string(place.first_triangle + t) +
                        " uses vertex " + std::to_string(v) + ", but " + range);
      }
    }
    if (twice_area(positions[tri[0] - first_vertex], positions[tri[1] - first_vertex],
                   positions[tri[2] - first_vertex]) == 0.0) {
      throw bad_input(name + ": triangle " + std::to_string(place.first_triangle + t) +
                      " (0-based vertices " + std::to_string(tri[0]) + ", " +
                      std::to_string(tri[1]) + ", " + std::to_string(tri[2]) + ") has zero area");
    }
  }
}

void check_joint(const Joint& joint, const std::string& label) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(joint.origin[i]) || !std::isfinite(joint.axis[i])) {
      throw bad_input(label + ": joint origin or axis is not finite");
    }
  }
  const double norm = std::hypot(joint.axis[0], joint.axis[1], joint.axis[2]);
  if (std::abs(norm - 1.0) > 1e-9) {
    throw bad_input(label + ": joint axis has length " + format_number(norm) +
                    " (must be a unit vector)");
  }
  if (!std::isfinite(joint.lower) || !std::isfinite(joint.upper)) {
    throw bad_input(label + ": joint limits are not finite");
  }
  if (joint.lower > joint.upper) {
    throw bad_input(label + ": joint limits reversed (lower " + format_number(joint.lower) +
                    " > upper " + format_number(joint.upper) + ")");
  }
}

Aabb box_of(std::span<const Position> vertices) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  Aabb box{{kInf, kInf, kInf}, {-kInf, -kInf, -kInf}};
  for (const Position& p : vertices) {
    for (int i = 0; i < 3; ++i) {
      box.min[i] = std::min(box.min[i], p[i]);
      box.max[i] = std::max(box.max[i], p[i]);
    }
  }
  return box;
}

}  // namespace

Aabb bounding_box(const ArticulatedModel& model) { return box_of(model.vertices); }

Aabb bounding_box(const ArticulatedModel& model, const Part& part) {
  return box_of(std::span<const Position>(model.vertices)
                    .subspan(part.vertex_begin, part.vertex_end - part.vertex_begin));
}

void validate_mesh(std::span<const Position> positions, std::span<const Triangle> triangles,
                   std::string_view name) {
  check_mesh(positions, triangles, MeshPlace{}, std::string(name));
}

void validate_model(const ArticulatedModel& model, std::string_view name_view) {
  const std::string name(name_view);
  if (model.parts.empty()) throw bad_input(name + ": model has no parts");
  if (model.joints.size() + 1 != model.parts.size()) {
    throw bad_input(name + ": " + std::to_string(model.parts.size()) + " parts but " +
                    std::to_string(model.joints.size()) +
                    " joints (every part but the base needs one)");
  }
  uint32_t next_vertex = 0;
  uint32_t next_triangle = 0;
  for (std::size_t k = 0; k < model.parts.size(); ++k) {
    const Part& part = model.parts[k];
    const std::string label = name + ": " + part_label(model, k);
    const bool is_base = k + 1 == model.parts.size();
    const int expected_joint = is_base ? -1 : static_cast<int>(k);
    if (part.joint != expected_joint) {
      throw bad_input(label + ": has joint " + std::to_string(part.joint) + ", expected " +
                      std::to_string(expected_joint) +
                      (is_base ? " (the last part is the fixed base)" : ""));
    }
    if (part.vertex_begin != next_vertex || part.vertex_end < part.vertex_begin ||
        part.triangle_begin != next_triangle || part.triangle_end < part.triangle_begin) {
      throw bad_input(label + ": vertex or triangle range does not follow the previous part");
    }
    if (part.vertex_end > model.vertices.size() || part.triangle_end > model.triangles.size()) {
      throw bad_input(label + ": vertex or triangle range past the merged mesh");
    }
    const std::span<const Position> positions =
        std::span<const Position>(model.vertices)
            .subspan(part.vertex_begin, part.vertex_end - part.vertex_begin);
    check_mesh(positions,
               std::span<const Triangle>(model.triangles)
                   .subspan(part.triangle_begin, part.triangle_end - part.triangle_begin),
               MeshPlace{true, part.vertex_begin, part.triangle_begin}, label);
    std::unordered_map<PositionKey, uint32_t, PositionKeyHash> seen;
    seen.reserve(positions.size());
    for (uint32_t v = part.vertex_begin; v < part.vertex_end; ++v) {
      const auto [it, inserted] = seen.emplace(PositionKey(model.vertices[v]), v);
      if (!inserted) {
        throw bad_input(label + ": vertices " + std::to_string(it->second) + " and " +
                        std::to_string(v) + " have the same coordinates (not welded)");
      }
    }
    if (!is_base) check_joint(model.joints[k], label);
    for (const uint32_t c : part.contacts) {
      if (c >= model.vertices.size()) {
        throw bad_input(label + ": contact vertex " + std::to_string(c) + " out of range (" +
                        std::to_string(model.vertices.size()) + " vertices)");
      }
    }
    next_vertex = part.vertex_end;
    next_triangle = part.triangle_end;
  }
  if (next_vertex != model.vertices.size() || next_triangle != model.triangles.size()) {
    throw bad_input(name + ": the parts do not cover all " + std::to_string(model.vertices.size()) +
                    " vertices and " + std::to_string(model.triangles.size()) + " triangles");
  }
}

std::vector<uint32_t> weld_vertices(std::vector<Position>& positions,
                                    std::vector<Triangle>& triangles) {
  std::vector<uint32_t> remap(positions.size());
  std::unordered_map<PositionKey, uint32_t, PositionKeyHash> first_index;
  first_index.reserve(positions.size());
  std::vector<Position> welded;
  welded.reserve(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const auto [it, inserted] =
        first_index.emplace(PositionKey(positions[i]), static_cast<uint32_t>(welded.size()));
    if (inserted) welded.push_back(positions[i]);
    remap[i] = it->second;
  }
  for (Triangle& tri : triangles) {
    for (uint32_t& v : tri) {
      if (v >= remap.size()) throw internal_error("weld_vertices: triangle index out of range");
      v = remap[v];
    }
  }
  positions = std::move(welded);
  return remap;
}

std::vector<uint32_t> append_part(ArticulatedModel& model, std::string name,
                                  std::vector<Position> positions, std::vector<Triangle> triangles,
                                  const std::optional<Joint>& joint) {
  std::vector<uint32_t> remap = weld_vertices(positions, triangles);
  const auto first_vertex = static_cast<uint32_t>(model.vertices.size());
  for (uint32_t& v : remap) v += first_vertex;
  for (Triangle& tri : triangles) {
    for (uint32_t& v : tri) v += first_vertex;
  }

  Part part;
  part.name = std::move(name);
  part.vertex_begin = first_vertex;
  part.vertex_end = first_vertex + static_cast<uint32_t>(positions.size());
  part.triangle_begin = static_cast<uint32_t>(model.triangles.size());
  part.triangle_end = part.triangle_begin + static_cast<uint32_t>(triangles.size());
  if (joint) {
    part.joint = static_cast<int>(model.joints.size());
    model.joints.push_back(*joint);
  }
  model.vertices.insert(model.vertices.end(), positions.begin(), positions.end());
  model.triangles.insert(model.triangles.end(), triangles.begin(), triangles.end());
  model.parts.push_back(std::move(part));
  return remap;
}

}  // namespace hoifit
