// The procedural CAD models (synth_cad.hpp).
//
// Each model is a design function: given a cell size (cm), it builds the object's parts in
// centimetres, standing on y = 0, centred in x, its body's front at z = +depth / 2, with
// joints in the same units and "grips", points on each movable part where a hand grabs it.
// make_category_models then picks the cell size that brings the triangle count nearest to
// kSynthTriangleTarget, and moves the design into the canonical frame (centred, largest
// extent 1); each grip becomes the nearest vertex of its part.
#include "hoifit/synth_cad.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <optional>
#include <utility>

#include "hoifit/error.hpp"
#include "synth/mesh_builder.hpp"

namespace hoifit {
namespace {

using synth::MeshBuilder;
using synth::Vec3;

constexpr double radians(double degrees) { return degrees * std::numbers::pi / 180.0; }

// The gap between a body's front and the back of its doors and drawer fronts (cm).
constexpr double kGap = 0.3;
// The least number of cells along a handle's length (see MeshBuilder::box), for handles
// along x and along y.
constexpr std::array<uint32_t, 3> kAlongX{4, 1, 1}, kAlongY{1, 4, 1};

// One part of a design.
struct PartDesign {
  explicit PartDesign(double cell) : mesh(cell) {}
  MeshBuilder mesh;
  std::optional<Joint> joint;  // none for the base; origin (and prismatic limits) in cm
  std::vector<Vec3> grips;     // each becomes a contact vertex (the nearest one of the part)
};

// The parts of one object: the movable parts in motion.json order, and the base.
struct Design {
  explicit Design(double cell_size) : cell(cell_size), base(cell_size) {}
  // Adds a movable part. The reference is valid until the next call.
  PartDesign& add_movable(const Joint& joint) {
    movable.emplace_back(cell);
    movable.back().joint = joint;
    return movable.back();
  }
  size_t triangle_count() const {
    size_t n = base.mesh.triangles().size();
    for (const PartDesign& part : movable) n += part.mesh.triangles().size();
    return n;
  }

  double cell;
  std::vector<PartDesign> movable;
  PartDesign base;
};

using DesignFn = Design (*)(double cell);

// --- Joints. All open for positive motion, from 0 (closed). -----------------------------

// A door hinged on a vertical edge at (x, z). Its free edge swings toward +z: a left hinge
// turns about -y, a right hinge about +y.
Joint side_hinge(double x, double z, bool left, double upper_degrees) {
  return {JointType::Revolute, {x, 0, z}, {0, left ? -1.0 : 1.0, 0}, 0, radians(upper_degrees)};
}

// A door hinged on its bottom edge at (y, z); its top edge falls toward +z (axis +x).
Joint bottom_hinge(double y, double z, double upper_degrees) {
  return {JointType::Revolute, {0, y, z}, {1, 0, 0}, 0, radians(upper_degrees)};
}

// A lid hinged on its rear edge at (y, z); its front edge rises (axis -x).
Joint rear_hinge(double y, double z, double upper_degrees) {
  return {JointType::Revolute, {0, y, z}, {-1, 0, 0}, 0, radians(upper_degrees)};
}

// A drawer sliding out along +z by up to `travel` cm.
Joint slide(const Vec3& origin, double travel) {
  return {JointType::Prismatic, origin, {0, 0, 1}, 0, travel};
}

// --- Geometry (cm). ----------------------------------------------------------------------

// An open-fronted carcass: back, side, bottom and top walls of thickness t around the box
// [x0, x1] x [y0, y1] x [z0, z1]; the front (z = z1) is open.
void carcass(MeshBuilder& m, double x0, double x1, double y0, double y1, double z0, double z1,
             double t) {
  m.box({x0, y0, z0}, {x1, y1, z0 + t});
  m.box({x0, y0, z0 + t}, {x0 + t, y1, z1});
  m.box({x1 - t, y0, z0 + t}, {x1, y1, z1});
  m.box({x0 + t, y0, z0 + t}, {x1 - t, y0 + t, z1});
  m.box({x0 + t, y1 - t, z0 + t}, {x1 - t, y1, z1});
}

// A horizontal shelf or divider of thickness t centred at height y inside a carcass.
void shelf(MeshBuilder& m, double x0, double x1, double y, double z0, double z1, double t) {
  m.box({x0 + t, y - t / 2, z0 + t}, {x1 - t, y + t / 2, z1});
}

// Grips at `count` points evenly inside the segment a..b (not at its ends).
void add_grips(PartDesign& part, const Vec3& a, const Vec3& b, int count) {
  for (int i = 1; i <= count; ++i) {
    const double f = double(i) / (count + 1);
    part.grips.push_back(
        {a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])});
  }
}

// A bar handle on a face at z = front: two stand-offs and a bar, centred at (cx, cy),
// `length` long along x (horizontal) or y (vertical). Its front gets 4 grips.
void bar_handle(PartDesign& part, bool horizontal, double cx, double cy, double length,
                double front) {
  const int along = horizontal ? 0 : 1, across = horizontal ? 1 : 0;
  const auto span = [&](double a0, double a1, double c0, double c1, double z0, double z1,
                        const std::array<uint32_t, 3>& min_cells) {
    Vec3 lo{0, 0, z0}, hi{0, 0, z1};
    lo[along] = a0;
    hi[along] = a1;
    lo[across] = c0;
    hi[across] = c1;
    part.mesh.box(lo, hi, min_cells);
  };
  const double ca = horizontal ? cx : cy, cc = horizontal ? cy : cx, h = length / 2;
  span(ca - h, ca - h + 2, cc - 0.8, cc + 0.8, front, front + 2, {1, 1, 1});  // stand-offs
  span(ca + h - 2, ca + h, cc - 0.8, cc + 0.8, front, front + 2, {1, 1, 1});
  span(ca - h, ca + h, cc - 1, cc + 1, front + 2, front + 3.5, horizontal ? kAlongX : kAlongY);
  Vec3 a{cx, cy, front + 3.5}, b{cx, cy, front + 3.5};
  a[along] = ca - h;
  b[along] = ca + h;
  add_grips(part, a, b, 4);
}

// A door hinged on its left or right edge covering [x0, x1] x [y0, y1] in front of a body
// whose front is at z = front, `thick` deep, with a vertical bar handle near its free edge.
void side_door(Design& d, double x0, double x1, double y0, double y1, double front, double thick,
               bool left, double upper_degrees, double handle_length, double handle_y) {
  PartDesign& door = d.add_movable(side_hinge(left ? x0 : x1, front + kGap, left, upper_degrees));
  door.mesh.box({x0, y0, front + kGap}, {x1, y1, front + kGap + thick});
  const double inset = std::min(5.0, 0.12 * (x1 - x0));
  bar_handle(door, false, left ? x1 - inset : x0 + inset, handle_y, handle_length,
             front + kGap + thick);
}

// A door hinged on its bottom edge covering [x0, x1] x [y0, y1] in front of z = front, with a
// horizontal bar handle near its top edge.
void bottom_door(Design& d, double x0, double x1, double y0, double y1, double front, double thick,
                 double upper_degrees) {
  PartDesign& door = d.add_movable(bottom_hinge(y0, front + kGap, upper_degrees));
  door.mesh.box({x0, y0, front + kGap}, {x1, y1, front + kGap + thick});
  const double inset = std::min(5.0, 0.12 * (y1 - y0));
  bar_handle(door, true, (x0 + x1) / 2, y1 - inset, 0.6 * (x1 - x0), front + kGap + thick);
}

// A drawer for the compartment [x0, x1] x [y0, y1] (inside its walls, which are t thick)
// of a body whose front is at z = front: a front panel over the compartment's walls, an
// open-topped bin `depth` deep behind it and a horizontal bar handle. It slides out by
// 85 % of its depth (a full-extension runner).
void drawer(Design& d, double x0, double x1, double y0, double y1, double front, double depth,
            double t) {
  const double zf = front + kGap;
  PartDesign& part = d.add_movable(slide({(x0 + x1) / 2, (y0 + y1) / 2, zf}, 0.85 * depth));
  const double px0 = x0 - t / 2 + 0.2, px1 = x1 + t / 2 - 0.2;
  part.mesh.box({px0, y0 - t / 2 + 0.2, zf}, {px1, y1 + t / 2 - 0.2, zf + 2});
  const double bx0 = x0 + 0.3, bx1 = x1 - 0.3, by0 = y0 + 0.3;
  const double by1 = y0 + 0.75 * (y1 - y0), zb = zf - depth, w = 1.2;
  part.mesh.box({bx0, by0, zb}, {bx0 + w, by1, zf});              // left side
  part.mesh.box({bx1 - w, by0, zb}, {bx1, by1, zf});              // right side
  part.mesh.box({bx0 + w, by0, zb}, {bx1 - w, by1, zb + w});      // back
  part.mesh.box({bx0 + w, by0, zb + w}, {bx1 - w, by0 + w, zf});  // bottom
  bar_handle(part, true, (x0 + x1) / 2, (y0 + y1) / 2, std::min(30.0, 0.45 * (x1 - x0)), zf + 2);
}

// A chest of `n` equal drawers, w x h x dp cm, on a plinth.
Design chest(double cell, double w, double h, double dp, int n) {
  Design d(cell);
  const double t = 1.8, plinth = 6, z0 = -dp / 2, z1 = dp / 2;
  d.base.mesh.box({-w / 2 + 2, 0, z0 + 2}, {w / 2 - 2, plinth, z1 - 3});
  carcass(d.base.mesh, -w / 2, w / 2, plinth, h, z0, z1, t);
  // Compartment k spans [yk + t/2, yk+1 - t/2] between the dividers at y0 + k * pitch.
  const double y_lo = plinth + t / 2, pitch = (h - t / 2 - y_lo) / n;
  for (int k = 1; k < n; ++k) shelf(d.base.mesh, -w / 2, w / 2, y_lo + k * pitch, z0, z1, t);
  for (int k = n - 1; k >= 0; --k) {  // top drawer first
    drawer(d, -w / 2 + t, w / 2 - t, y_lo + k * pitch + t / 2, y_lo + (k + 1) * pitch - t / 2, z1,
           dp - t - 3, t);
  }
  return d;
}

// --- The models, per category (w x h x d in cm). -----------------------------------------

// Refrigerators: 70 x 175 x 68 hinged left; 80 x 185 x 70 hinged right; fridge over a
// freezer drawer; side-by-side doors.
Design fridge_left(double cell) {
  Design d(cell);
  carcass(d.base.mesh, -35, 35, 0, 175, -34, 34, 3);
  shelf(d.base.mesh, -35, 35, 60, -34, 34, 2);
  shelf(d.base.mesh, -35, 35, 115, -34, 34, 2);
  side_door(d, -35, 35, 0, 175, 34, 5, true, 115, 50, 115);
  return d;
}

Design fridge_right(double cell) {
  Design d(cell);
  carcass(d.base.mesh, -40, 40, 0, 185, -35, 35, 3);
  shelf(d.base.mesh, -40, 40, 70, -35, 35, 2);
  shelf(d.base.mesh, -40, 40, 125, -35, 35, 2);
  side_door(d, -40, 40, 0, 185, 35, 5, false, 115, 55, 120);
  return d;
}

Design fridge_over_freezer(double cell) {
  Design d(cell);
  const double t = 3;
  carcass(d.base.mesh, -37.5, 37.5, 0, 180, -35, 35, t);
  shelf(d.base.mesh, -37.5, 37.5, 66, -35, 35, t);
  side_door(d, -37.5, 37.5, 67.5, 180, 35, 5, true, 110, 45, 100);
  drawer(d, -37.5 + t, 37.5 - t, t, 66 - t / 2, 35, 55, t);
  return d;
}

Design fridge_side_by_side(double cell) {
  Design d(cell);
  const double t = 3;
  carcass(d.base.mesh, -45, 45, 0, 180, -36, 36, t);
  d.base.mesh.box({-t / 2, t, -36 + t}, {t / 2, 180 - t, 36});
  side_door(d, -45, -0.3, 0, 180, 36, 5, true, 110, 60, 110);
  side_door(d, 0.3, 45, 0, 180, 36, 5, false, 110, 60, 110);
  return d;
}

// Dishwashers (bottom-hinged doors): built-in 60 x 85 x 60; slimline 45 x 85 x 58 with a
// control strip; countertop 55 x 44 x 50.
Design dishwasher_builtin(double cell) {
  Design d(cell);
  d.base.mesh.box({-30, 0, -30}, {30, 9, 28});  // plinth
  carcass(d.base.mesh, -30, 30, 9, 85, -30, 30, 2);
  d.base.mesh.box({-27, 30, -27}, {27, 31.5, 27});  // racks
  d.base.mesh.box({-27, 55, -27}, {27, 56.5, 27});
  bottom_door(d, -30, 30, 9, 85, 30, 4, 90);
  return d;
}

Design dishwasher_slim(double cell) {
  Design d(cell);
  d.base.mesh.box({-22.5, 0, -29}, {22.5, 9, 27});
  carcass(d.base.mesh, -22.5, 22.5, 9, 75, -29, 29, 2);
  d.base.mesh.box({-22.5, 75, -29}, {22.5, 85, 33.3});  // control strip, flush with the door
  d.base.mesh.box({-20, 38, -26}, {20, 39.5, 26});
  bottom_door(d, -22.5, 22.5, 9, 74.8, 29, 4, 85);
  return d;
}

Design dishwasher_countertop(double cell) {
  Design d(cell);
  carcass(d.base.mesh, -27.5, 27.5, 0, 36, -25, 25, 2);
  d.base.mesh.box({-27.5, 36, -25}, {27.5, 44, 28.3});  // control strip
  d.base.mesh.box({-25, 14, -23}, {25, 15.5, 23});
  bottom_door(d, -27.5, 27.5, 0, 35.8, 25, 3, 90);
  return d;
}

// Microwaves (doors hinged on the left): 50 x 30 x 38 with a control panel on the right;
// 55 x 38 x 45 with a full-width door; over-the-range 76 x 40 x 40 with a vent strip.
Design microwave_panel(double cell) {
  Design d(cell);
  carcass(d.base.mesh, -25, 25, 0, 30, -19, 19, 1.5);
  d.base.mesh.box({11.5, 1.5, -17.5}, {12.5, 28.5, 19});   // cavity wall
  d.base.mesh.box({12.5, 0, 19}, {25, 30, 22.3});          // control panel
  d.base.mesh.cylinder({18.75, 20, 22.3}, 2, 2, 1.5, 16);  // knob
  side_door(d, -25, 12.2, 0, 30, 19, 3, true, 110, 18, 15);
  return d;
}

Design microwave_wide(double cell) {
  Design d(cell);
  carcass(d.base.mesh, -27.5, 27.5, 0, 38, -22.5, 22.5, 1.5);
  d.base.mesh.cylinder({0, 1.5, 0}, 1, 14, 0.6, 24);  // turntable
  side_door(d, -27.5, 27.5, 0, 38, 22.5, 3, true, 105, 26, 19);
  return d;
}

Design microwave_over_range(double cell) {
  Design d(cell);
  carcass(d.base.mesh, -38, 38, 0, 34, -20, 20, 1.5);
  d.base.mesh.box({-38, 34, -20}, {38, 40, 23.3});    // vent strip
  d.base.mesh.box({17, 1.5, -18.5}, {18, 32.5, 20});  // cavity wall
  d.base.mesh.box({18, 0, 20}, {38, 34, 23.3});       // control panel
  side_door(d, -38, 17.7, 0, 34, 20, 3, true, 100, 22, 17);
  return d;
}

// Ovens (bottom-hinged doors): a range 60 x 105 x 60 with a cooktop and a back panel; a
// wall oven 60 x 60 x 56; a double wall oven 76 x 100 x 56.
Design oven_range(double cell) {
  Design d(cell);
  d.base.mesh.box({-30, 0, -30}, {30, 12, 30});  // drawer plinth
  carcass(d.base.mesh, -30, 30, 12, 78, -30, 30, 2.5);
  d.base.mesh.box({-30, 78, -30}, {30, 90, 30});    // cooktop block
  d.base.mesh.box({-30, 90, -30}, {30, 105, -26});  // back panel
  for (double x : {-15.0, 15.0}) {
    for (double z : {-12.0, 12.0}) d.base.mesh.cylinder({x, 90, z}, 1, 8, 1, 20);  // burners
  }
  for (double x : {-21.0, -7.0, 7.0, 21.0}) d.base.mesh.cylinder({x, 84, 30}, 2, 2, 2, 12);
  bottom_door(d, -30, 30, 12, 77.8, 30, 4, 90);
  return d;
}

Design oven_wall(double cell) {
  Design d(cell);
  carcass(d.base.mesh, -30, 30, 0, 48, -28, 28, 2.5);
  d.base.mesh.box({-30, 48, -28}, {30, 60, 32.8});  // control strip
  bottom_door(d, -30, 30, 0, 47.8, 28, 4.5, 90);
  return d;
}

Design oven_double(double cell) {
  Design d(cell);
  carcass(d.base.mesh, -38, 38, 0, 88, -28, 28, 2.5);
  shelf(d.base.mesh, -38, 38, 44, -28, 28, 2.5);
  d.base.mesh.box({-38, 88, -28}, {38, 100, 32.8});
  bottom_door(d, -38, 38, 44.2, 87.8, 28, 4.5, 90);
  bottom_door(d, -38, 38, 0, 43.8, 28, 4.5, 90);
  return d;
}

// Washing machines: front loaders with a round door hinged on the left (60 x 85 x 60) or
// on the right (50 x 70 x 50), and a top loader with a rear-hinged lid (65 x 95 x 65).
//
// A round door (radius r, 5 cm thick, centred at (cx, cy) in front of z = front) hinged on
// its left or right edge. The hinge is on the door's front face, as on a hinge arm: an axis
// at its back would swing the door's edge into the body.
void round_door(Design& d, double cx, double cy, double r, double front, bool left) {
  PartDesign& door = d.add_movable(side_hinge(left ? cx - r : cx + r, front + kGap + 5, left, 120));
  door.mesh.cylinder({cx, cy, front + kGap}, 2, r, 5, 32);
  const double hx = left ? cx + r - 3.5 : cx - r + 1;  // the handle near the free edge
  door.mesh.box({hx, cy - 6, front + kGap + 5}, {hx + 2.5, cy + 6, front + kGap + 7.5}, kAlongY);
  add_grips(door, {hx + 1.25, cy - 6, front + kGap + 7.5}, {hx + 1.25, cy + 6, front + kGap + 7.5},
            4);
}

Design washer_front_left(double cell) {
  Design d(cell);
  d.base.mesh.box({-30, 0, -30}, {30, 85, 30});
  d.base.mesh.box({-27, 72, 30}, {-10, 80, 31});    // detergent drawer
  d.base.mesh.cylinder({18, 76, 30}, 2, 3, 2, 16);  // programme knob
  round_door(d, 0, 40, 17, 30, true);
  return d;
}

Design washer_front_right(double cell) {
  Design d(cell);
  d.base.mesh.box({-25, 0, -25}, {25, 70, 25});
  d.base.mesh.box({10, 60, 25}, {22, 66, 26});
  d.base.mesh.cylinder({-14, 63, 25}, 2, 2.5, 2, 16);
  round_door(d, 0, 32, 18, 25, false);
  return d;
}

Design washer_top(double cell) {
  Design d(cell);
  d.base.mesh.box({-32.5, 0, -32.5}, {32.5, 95, 32.5});
  d.base.mesh.box({-32.5, 95, -32.5}, {32.5, 107, -22.5});  // console
  // Hinged on the lid's top rear edge, so that its back edge swings forward, clear of the
  // console.
  PartDesign& lid = d.add_movable(rear_hinge(97.5, -22.5 + kGap, 90));
  lid.mesh.box({-30.5, 95 + kGap, -22.5 + kGap}, {30.5, 97.5, 29});
  lid.mesh.box({-8, 95 + kGap, 29}, {8, 97.5, 31}, kAlongX);  // lip
  add_grips(lid, {-8, 97.5, 31}, {8, 97.5, 31}, 4);
  return d;
}

// Trashcans (lids hinged at the rear): a square pedal bin 30 x 45 x 30, a round bin
// (radius 15, 50 high), a slim bin 25 x 65 x 38.
void top_lid(Design& d, double w, double h, double dp, double upper_degrees) {
  PartDesign& lid = d.add_movable(rear_hinge(h + kGap, -dp / 2, upper_degrees));
  lid.mesh.box({-w / 2, h + kGap, -dp / 2}, {w / 2, h + kGap + 2.5, dp / 2});
  lid.mesh.box({-5, h + kGap + 0.5, dp / 2}, {5, h + kGap + 2.5, dp / 2 + 2},  // tab
               kAlongX);
  add_grips(lid, {-5, h + kGap + 2.5, dp / 2 + 2}, {5, h + kGap + 2.5, dp / 2 + 2}, 4);
}

Design trashcan_square(double cell) {
  Design d(cell);
  d.base.mesh.box({-15, 0, -15}, {15, 45, 15});
  d.base.mesh.box({-6, 0, 15}, {6, 2, 21});  // pedal
  top_lid(d, 30, 45, 30, 100);
  return d;
}

Design trashcan_round(double cell) {
  Design d(cell);
  d.base.mesh.cylinder({0, 0, 0}, 1, 15, 50, 32);
  d.base.mesh.box({-4, 46, -16.5}, {4, 50, -14});  // hinge block
  PartDesign& lid = d.add_movable(rear_hinge(50 + kGap, -15.5, 100));
  lid.mesh.cylinder({0, 50 + kGap, 0}, 1, 15.5, 2.5, 32);
  lid.mesh.box({-4, 50 + kGap + 0.5, 15.3}, {4, 50 + kGap + 2.5, 17.5}, kAlongX);
  add_grips(lid, {-4, 50 + kGap + 2.5, 17.5}, {4, 50 + kGap + 2.5, 17.5}, 4);
  return d;
}

Design trashcan_slim(double cell) {
  Design d(cell);
  d.base.mesh.box({-12.5, 0, -19}, {12.5, 65, 19});
  d.base.mesh.box({-5, 0, 19}, {5, 2, 24});
  top_lid(d, 25, 65, 38, 110);
  return d;
}

// Laptops (lids hinged about the rear edge of the base), closed at rest: w x d, base and
// lid thickness, opening limit. Their proportions differ (w / d 1.55, 1.25, 1.76) by more
// than a synthetic scene's per-axis size jitter of 10 %, or the model could not be told.
Design laptop(double cell, double w, double dp, double base, double lid_thickness,
              double upper_degrees) {
  Design d(cell);
  d.base.mesh.box({-w / 2, 0, -dp / 2}, {w / 2, base, dp / 2});
  d.base.mesh.box({-w / 2 + 2, base, -dp / 2 + 2}, {w / 2 - 2, base + 0.15, 0.1 * dp});  // keys
  const double y = base + 0.2;
  PartDesign& lid = d.add_movable(rear_hinge(y, -dp / 2, upper_degrees));
  lid.mesh.box({-w / 2, y, -dp / 2}, {w / 2, y + lid_thickness, dp / 2});
  add_grips(lid, {-0.3 * w, y + lid_thickness, dp / 2}, {0.3 * w, y + lid_thickness, dp / 2}, 4);
  return d;
}

Design laptop_ultrabook(double cell) { return laptop(cell, 34, 22, 1.5, 0.7, 135); }
Design laptop_thick(double cell) { return laptop(cell, 30, 24, 2.6, 1.2, 120); }
Design laptop_convertible(double cell) { return laptop(cell, 37, 21, 1.1, 0.5, 150); }

// Revolute storage: a single-door cabinet 45 x 75 x 40 hinged left; a two-door sideboard
// 90 x 85 x 45; a two-door wardrobe 100 x 190 x 58; a wall cabinet 60 x 40 x 32 hinged
// right.
Design cabinet_single(double cell) {
  Design d(cell);
  carcass(d.base.mesh, -22.5, 22.5, 0, 75, -20, 20, 1.8);
  shelf(d.base.mesh, -22.5, 22.5, 38, -20, 20, 1.8);
  side_door(d, -22.5, 22.5, 0, 75, 20, 2, true, 110, 14, 55);
  return d;
}

Design cabinet_sideboard(double cell) {
  Design d(cell);
  d.base.mesh.box({-43, 0, -20}, {43, 8, 20});  // plinth
  carcass(d.base.mesh, -45, 45, 8, 85, -22.5, 22.5, 1.8);
  shelf(d.base.mesh, -45, 45, 46, -22.5, 22.5, 1.8);
  side_door(d, -45, -0.2, 8, 85, 22.5, 2, true, 110, 18, 60);
  side_door(d, 0.2, 45, 8, 85, 22.5, 2, false, 110, 18, 60);
  return d;
}

Design cabinet_wardrobe(double cell) {
  Design d(cell);
  carcass(d.base.mesh, -50, 50, 0, 190, -29, 29, 2);
  shelf(d.base.mesh, -50, 50, 165, -29, 29, 2);
  d.base.mesh.cylinder({-48, 155, 0}, 0, 1.5, 96, 12);  // hanging rail
  side_door(d, -50, -0.2, 0, 190, 29, 2.2, true, 110, 40, 105);
  side_door(d, 0.2, 50, 0, 190, 29, 2.2, false, 110, 40, 105);
  return d;
}

Design cabinet_wall(double cell) {
  Design d(cell);
  carcass(d.base.mesh, -30, 30, 0, 40, -16, 16, 1.6);
  side_door(d, -30, 30, 0, 40, 16, 1.8, false, 100, 12, 12);
  return d;
}

// Prismatic storage: chests of 2 (80 x 50 x 45), 3 (60 x 78 x 45) and 4 (45 x 105 x 45)
// drawers.
Design chest_two(double cell) { return chest(cell, 80, 50, 45, 2); }
Design chest_three(double cell) { return chest(cell, 60, 78, 45, 3); }
Design chest_four(double cell) { return chest(cell, 45, 105, 45, 4); }

struct CategoryDesigns {
  std::string_view category;
  std::vector<DesignFn> designs;  // model k has id synth_<category>_<k + 1, two digits>
};

const std::vector<CategoryDesigns>& catalogue() {
  static const std::vector<CategoryDesigns> table = {
      {"dishwasher", {dishwasher_builtin, dishwasher_slim, dishwasher_countertop}},
      {"laptop", {laptop_ultrabook, laptop_thick, laptop_convertible}},
      {"microwave", {microwave_panel, microwave_wide, microwave_over_range}},
      {"refrigerator", {fridge_left, fridge_right, fridge_over_freezer, fridge_side_by_side}},
      {"trashcan", {trashcan_square, trashcan_round, trashcan_slim}},
      {"washingmachine", {washer_front_left, washer_front_right, washer_top}},
      {"oven", {oven_range, oven_wall, oven_double}},
      {"storage_revolute", {cabinet_single, cabinet_sideboard, cabinet_wardrobe, cabinet_wall}},
      {"storage_prismatic", {chest_two, chest_three, chest_four}},
  };
  return table;
}

// --- From a design to a model. -----------------------------------------------------------

// The box of every vertex of the design.
Aabb design_box(const Design& d) {
  Aabb box{{1e30f, 1e30f, 1e30f}, {-1e30f, -1e30f, -1e30f}};
  const auto grow = [&](const PartDesign& part) {
    for (const auto& p : part.mesh.positions()) {
      for (int i = 0; i < 3; ++i) {
        box.min[i] = std::min(box.min[i], p[i]);
        box.max[i] = std::max(box.max[i], p[i]);
      }
    }
  };
  grow(d.base);
  for (const PartDesign& part : d.movable) grow(part);
  return box;
}

// The design in the canonical frame: centred on its box, largest extent 1.
ArticulatedModel to_model(const Design& d, std::string_view category, std::string id) {
  const Aabb box = design_box(d);
  Vec3 centre{};
  double extent = 0;
  for (int i = 0; i < 3; ++i) {
    centre[i] = 0.5 * (double(box.min[i]) + box.max[i]);
    extent = std::max(extent, double(box.max[i]) - box.min[i]);
  }
  const double scale = 1.0 / extent;
  const auto place = [&](const Vec3& p) {
    return Vec3{(p[0] - centre[0]) * scale, (p[1] - centre[1]) * scale, (p[2] - centre[2]) * scale};
  };

  ArticulatedModel model;
  model.category = std::string(category);
  model.id = std::move(id);
  const auto append = [&](const PartDesign& part) {
    std::vector<std::array<float, 3>> positions;
    positions.reserve(part.mesh.positions().size());
    for (const auto& p : part.mesh.positions()) {
      const Vec3 q = place({p[0], p[1], p[2]});
      positions.push_back({float(q[0]), float(q[1]), float(q[2])});
    }
    std::optional<Joint> joint = part.joint;
    if (joint) {
      joint->origin = place(joint->origin);
      if (joint->type == JointType::Prismatic) {
        joint->lower *= scale;
        joint->upper *= scale;
      }
    }
    const size_t k = model.parts.size();
    append_part(model, std::to_string(k) + "_rescaled_sapien", std::move(positions),
                part.mesh.triangles(), joint);
    // Each grip becomes the nearest welded vertex of this part not taken by another grip.
    Part& added = model.parts.back();
    for (const Vec3& grip : part.grips) {
      const Vec3 g = place(grip);
      uint32_t best = added.vertex_begin;
      double best_d2 = std::numeric_limits<double>::infinity();
      for (uint32_t v = added.vertex_begin; v < added.vertex_end; ++v) {
        if (std::find(added.contacts.begin(), added.contacts.end(), v) != added.contacts.end()) {
          continue;
        }
        const auto& p = model.vertices[v];
        const double d2 = (p[0] - g[0]) * (p[0] - g[0]) + (p[1] - g[1]) * (p[1] - g[1]) +
                          (p[2] - g[2]) * (p[2] - g[2]);
        if (d2 < best_d2) {
          best_d2 = d2;
          best = v;
        }
      }
      added.contacts.push_back(best);
    }
    std::sort(added.contacts.begin(), added.contacts.end());
  };
  for (const PartDesign& part : d.movable) append(part);
  append(d.base);
  validate_model(model, model.id);
  return model;
}

// Builds a design at the cell size whose triangle count is nearest kSynthTriangleTarget:
// cells from a quarter of the object's size down, 4 % smaller each step, until the count
// is well past the target.
ArticulatedModel make_model(DesignFn design, std::string_view category, std::string id) {
  const Aabb box = design_box(design(std::numeric_limits<double>::infinity()));
  double size = 0;
  for (int i = 0; i < 3; ++i) size = std::max(size, double(box.max[i]) - box.min[i]);
  double best_cell = size / 4;
  long best_miss = std::numeric_limits<long>::max();
  for (double cell = size / 4; cell > size / 1000; cell *= 0.96) {
    const long count = long(design(cell).triangle_count());
    const long miss = std::labs(count - long(kSynthTriangleTarget));
    if (miss < best_miss) {
      best_miss = miss;
      best_cell = cell;
    }
    if (count > 2 * long(kSynthTriangleTarget)) break;
  }
  return to_model(design(best_cell), category, std::move(id));
}

}  // namespace

std::vector<std::string> synth_categories() {
  std::vector<std::string> names;
  for (const CategoryDesigns& entry : catalogue()) names.emplace_back(entry.category);
  return names;
}

std::vector<ArticulatedModel> make_category_models(std::string_view category) {
  for (const CategoryDesigns& entry : catalogue()) {
    if (entry.category != category) continue;
    std::vector<ArticulatedModel> models;
    for (size_t k = 0; k < entry.designs.size(); ++k) {
      const std::string number = (k + 1 < 10 ? "0" : "") + std::to_string(k + 1);
      models.push_back(
          make_model(entry.designs[k], category, "synth_" + std::string(category) + "_" + number));
    }
    return models;
  }
  throw bad_input("unknown synthetic CAD category \"" + std::string(category) + "\"");
}

std::optional<std::array<double, 3>> synth_model_size_cm(const std::string& id) {
  for (const CategoryDesigns& entry : catalogue()) {
    const std::string prefix = "synth_" + std::string(entry.category) + "_";
    if (id.size() != prefix.size() + 2 || id.compare(0, prefix.size(), prefix) != 0) continue;
    const char a = id[prefix.size()], b = id[prefix.size() + 1];
    if (a < '0' || a > '9' || b < '0' || b > '9') return std::nullopt;
    const int k = (a - '0') * 10 + (b - '0') - 1;
    if (k < 0 || k >= int(entry.designs.size())) return std::nullopt;
    const Aabb box = design_box(entry.designs[size_t(k)](std::numeric_limits<double>::infinity()));
    return std::array<double, 3>{double(box.max[0]) - box.min[0], double(box.max[1]) - box.min[1],
                                 double(box.max[2]) - box.min[2]};
  }
  return std::nullopt;
}

}  // namespace hoifit
