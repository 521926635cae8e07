// hoifit: closed, subdivided primitives for the procedural CAD models (synth_cad.hpp).
//
// A MeshBuilder collects the triangles of one part as separate closed components (boxes,
// cylinders), in any units. Faces are split into cells no longer than `cell` along either
// side, so that the caller can tune the triangle count of a whole model with one number.
// Coordinates of shared lattice points are computed by the same expression on every face,
// so that append_part's welding (exact float equality) joins the faces of a component.
// Triangles are wound counter-clockwise seen from outside.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

namespace hoifit::synth {

using Vec3 = std::array<double, 3>;

class MeshBuilder {
 public:
  explicit MeshBuilder(double cell) : cell_(cell) {}

  // A closed axis-aligned box from `lo` to `hi` (lo < hi in every coordinate), its edges
  // along coordinate i split into at least min_cells[i] cells (handles are split along
  // their length, so that the vertices nearest to points on their front lie on that front).
  void box(const Vec3& lo, const Vec3& hi, const std::array<uint32_t, 3>& min_cells = {1, 1, 1});
  // A closed cylinder (`segments` sides) of the given radius whose axis is coordinate
  // `axis` (0 x, 1 y, 2 z), running from `centre[axis]` to `centre[axis] + length`.
  void cylinder(const Vec3& centre, int axis, double radius, double length, uint32_t segments);

  const std::vector<std::array<float, 3>>& positions() const { return positions_; }
  const std::vector<std::array<uint32_t, 3>>& triangles() const { return triangles_; }

 private:
  uint32_t add(const Vec3& p);
  // Adds the quad a b c d (in order around it) as two triangles facing `outward`.
  void quad(uint32_t a, uint32_t b, uint32_t c, uint32_t d, const Vec3& outward);
  void triangle(uint32_t a, uint32_t b, uint32_t c, const Vec3& outward);
  // The number of cells along a side of this length (at least `min_cells`).
  uint32_t cells(double length, uint32_t min_cells = 1) const;

  double cell_;
  std::vector<std::array<float, 3>> positions_;
  std::vector<std::array<uint32_t, 3>> triangles_;
};

}  // namespace hoifit::synth
