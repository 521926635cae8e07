// The pictures of a fit (render.hpp): frame overlays, contact sheet, top view, plots, MP4.
#include "hoifit/render.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <future>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "hoifit/cad.hpp"
#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/raster.hpp"

extern char** environ;

namespace fs = std::filesystem;

namespace hoifit {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kObjectAlpha = 0.6;
constexpr Rgb8 kWhite{255, 255, 255}, kBlack{0, 0, 0}, kInk{30, 30, 30}, kContactPath{0, 150, 180},
    kTrueCentre{220, 0, 0};

std::string fmt(const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof text, format, value);
  return text;
}

std::string frame_name(std::size_t t) {
  char text[32];
  std::snprintf(text, sizeof text, "frame_%04zu.png", t);
  return text;
}

// The palm vertex of the chosen hand in the video's body layout.
uint32_t palm_vertex(const RenderInputs& in) {
  return in.result.hand == Hand::Left ? in.video.body.left_palm : in.video.body.right_palm;
}

bool is_revolute(const RenderInputs& in) {
  return in.model.joints.at(in.result.part).type == JointType::Revolute;
}

bool finite_all(const auto& values) {
  return std::all_of(std::begin(values), std::end(values),
                     [](double v) { return std::isfinite(v); });
}

// Lambert shading of one face: 0.3 ambient + 0.7 |n . light| (either winding).
double face_shade(const float* vertices, const std::array<uint32_t, 3>& tri, const Vec3d& light) {
  const float* a = &vertices[3 * std::size_t(tri[0])];
  const float* b = &vertices[3 * std::size_t(tri[1])];
  const float* c = &vertices[3 * std::size_t(tri[2])];
  const Vec3d e1{double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
  const Vec3d e2{double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
  const Vec3d n{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                e1[0] * e2[1] - e1[1] * e2[0]};
  const double len = std::hypot(n[0], n[1], n[2]) * std::hypot(light[0], light[1], light[2]);
  if (!(len > 0)) return 0.3;
  return 0.3 + 0.7 * std::abs(n[0] * light[0] + n[1] * light[1] + n[2] * light[2]) / len;
}

Rgb8 shaded(Rgb8 c, double shade) {
  auto s = [shade](std::uint8_t v) {
    return std::uint8_t(std::clamp(std::lround(v * shade), 0L, 255L));
  };
  return {s(c.r), s(c.g), s(c.b)};
}

// A caption box: lines of white text on a translucent black band at (x, y).
void draw_caption(RgbImage& image, int x, int y, const std::vector<std::string>& lines, int scale) {
  int w = 0;
  for (const auto& l : lines) w = std::max(w, text_width(l, scale));
  const int line_h = kFontLineHeight * scale, pad = 3 * scale;
  fill_rect(image, x, y, w + 2 * pad, int(lines.size()) * line_h + 2 * pad - 2 * scale, kBlack,
            0.6);
  for (std::size_t i = 0; i < lines.size(); ++i)
    draw_text(image, x + pad, y + pad + int(i) * line_h, lines[i], kWhite, scale);
}

struct LegendEntry {
  std::string label;
  Rgb8 colour;
};

// One row of colour swatches and labels on a translucent band; returns its height.
int draw_legend_row(RgbImage& image, int x, int y, const std::vector<LegendEntry>& entries,
                    int scale, Rgb8 text, Rgb8 band, double band_alpha) {
  const int sw = 7 * scale, pad = 3 * scale, gap = 2 * kFontAdvance * scale;
  int w = pad;
  for (const auto& e : entries) w += sw + 2 * scale + text_width(e.label, scale) + gap;
  const int h = 7 * scale + 2 * pad;
  fill_rect(image, x, y, w, h, band, band_alpha);
  int cx = x + pad;
  for (const auto& e : entries) {
    fill_rect(image, cx, y + pad, sw, sw, e.colour);
    cx += sw + 2 * scale;
    draw_text(image, cx, y + pad, e.label, text, scale);
    cx += text_width(e.label, scale) + gap;
  }
  return h;
}

// A camera-frame point (cm) in frame pixels; nullopt behind the camera.
std::optional<std::array<double, 2>> project(const Vec3d& p, double fx, double fy, double cx,
                                             double cy) {
  if (!(p[2] > 1e-6)) return std::nullopt;
  return std::array<double, 2>{fx * p[0] / p[2] + cx, fy * p[1] / p[2] + cy};
}

// ---------------------------------------------------------------------------------------
// Frame overlays
// ---------------------------------------------------------------------------------------

class OverlayRenderer {
 public:
  OverlayRenderer(const RenderInputs& in, unsigned threads)
      : in_(in), raster_(make_cpu_rasterizer(threads)) {
    auto scene = std::make_shared<RasterScene>();
    scene->width = uint32_t(in.video.width);
    scene->height = uint32_t(in.video.height);
    scene->models.push_back({uint32_t(in.model.vertices.size()), in.model.triangles});
    raster_->set_scene(scene);
    const Part& part = in.model.parts.at(in.result.part);
    moving_begin_ = part.triangle_begin;
    moving_end_ = part.triangle_end;
  }

  // The object, the mask outline and the dots over `frame` (no text).
  RgbImage overlay(std::size_t t, const RgbImage& frame) const {
    const Video& video = in_.video;
    if (frame.width != video.width || frame.height != video.height)
      throw bad_input(video.frames.at(t).image.string() + ": " + std::to_string(frame.width) + "x" +
                      std::to_string(frame.height) + " frame, expected " +
                      std::to_string(video.width) + "x" + std::to_string(video.height));
    RgbImage image = frame;
    const ObjectPose pose = result_pose(in_.result, in_.model, t);
    const std::vector<float> posed = pose_vertices(in_.model, pose);
    RasterItem item;
    const double cx = video.width / 2.0, cy = video.height / 2.0;
    item.K = {float(in_.focal_x), float(in_.focal_y), float(cx), float(cy)};
    const HardResult hard = raster_->render_hard({item}, posed);

    // Shade each face once, with the light at the camera (towards the face's centre).
    const auto& tris = in_.model.triangles;
    std::vector<Rgb8> face_colour(tris.size());
    for (std::size_t f = 0; f < tris.size(); ++f) {
      Vec3d centre{};
      for (uint32_t v : tris[f])
        for (int a = 0; a < 3; ++a) centre[a] += posed[3 * std::size_t(v) + a] / 3.0;
      const bool moving = f >= moving_begin_ && f < moving_end_;
      face_colour[f] =
          shaded(moving ? kPartColour : kBaseColour, face_shade(posed.data(), tris[f], centre));
    }
    const std::size_t pixels = std::size_t(video.width) * std::size_t(video.height);
    for (std::size_t i = 0; i < pixels; ++i) {
      const int32_t f = hard.face[i];
      if (f < 0) continue;
      blend_pixel(image, int(i % std::size_t(video.width)), int(i / std::size_t(video.width)),
                  face_colour[std::size_t(f)], kObjectAlpha);
    }

    draw_mask_outline(image, t);

    // Palm and contact vertex.
    const double radius = std::max(4.0, video.width / 160.0);
    std::optional<std::array<double, 2>> palm, contact;
    if (const auto& human = video.humans.at(t)) {
      const auto& p = human->vertices_2d.at(palm_vertex(in_));
      palm = std::array<double, 2>{p[0], p[1]};
    }
    contact = project(pose_vertex(in_.model, pose, in_.result.contact_vertex), in_.focal_x,
                      in_.focal_y, cx, cy);
    const auto& window = in_.result.interaction_frames;
    if (palm && contact && std::find(window.begin(), window.end(), t) != window.end())
      draw_line(image, (*palm)[0], (*palm)[1], (*contact)[0], (*contact)[1], kWhite,
                std::max(1, int(radius / 4)));
    if (palm) draw_dot(image, (*palm)[0], (*palm)[1], radius, kPalmColour, kWhite);
    // The contact dot smaller, on top: where the palm holds it, both stay visible.
    if (contact)
      draw_dot(image, (*contact)[0], (*contact)[1], 0.6 * radius, kContactColour, kBlack);
    return image;
  }

  // Caption (top left) and legend (bottom left).
  void annotate(RgbImage& image, std::size_t t) const {
    const FitResult& r = in_.result;
    const int scale = std::max(1, image.width / 640);
    const std::string unit = r.motion_unit;
    std::string motion = "motion " + fmt("%.1f", r.part_motion.at(t)) + " " + unit;
    if (in_.video.part_motion)
      motion += " (true " + fmt("%.1f", in_.video.part_motion->at(t)) + " " + unit + ")";
    const auto& window = r.interaction_frames;
    if (std::find(window.begin(), window.end(), t) != window.end()) motion += ", interacting";
    std::vector<std::string> lines = {
        r.video + " (" + r.category + ")  frame " + std::to_string(t) + " (of " +
            std::to_string(r.frames) + ")",
        "cad " + r.cad_id + ", part " + std::to_string(r.part) + " (" +
            (is_revolute(in_) ? "revolute" : "prismatic") + "), " + hand_name(r.hand) +
            " hand, contact vertex " + std::to_string(r.contact_vertex),
        motion};
    draw_caption(image, 4 * scale, 4 * scale, lines, scale);
    const int h = 7 * scale + 6 * scale;
    draw_legend_row(image, 4 * scale, image.height - h - 4 * scale,
                    {{"object", kBaseColour},
                     {"moving part", kPartColour},
                     {"target mask", kMaskColour},
                     {"palm", kPalmColour},
                     {"contact vertex", kContactColour}},
                    scale, kWhite, kBlack, 0.6);
  }

 private:
  // The mask's boundary, mapped from the padded square to the frame: frame pixels inside
  // the mask with a pixel `w` away (4 directions) outside it.
  void draw_mask_outline(RgbImage& image, std::size_t t) const {
    const Video& video = in_.video;
    const std::vector<float>& mask = video.masks.at(t);
    const int n = video.mask_size;
    const MaskSquare square = mask_square(video.width, video.height, n);
    const double k = square.factor, col_offset = square.col_offset, row_offset = square.row_offset;
    // The mask cell of every frame column and row (-1 outside the mask), once.
    auto cells = [&](int count, double offset) {
      std::vector<int> cell(static_cast<std::size_t>(count));
      for (int i = 0; i < count; ++i) {
        const int c = int(std::floor((i + 0.5 + offset) / k));
        cell[std::size_t(i)] = c >= 0 && c < n ? c : -1;
      }
      return cell;
    };
    const std::vector<int> column = cells(video.width, col_offset),
                           row = cells(video.height, row_offset);
    auto inside = [&](int x, int y) {
      if (x < 0 || y < 0 || x >= video.width || y >= video.height) return false;
      const int i = column[std::size_t(x)], j = row[std::size_t(y)];
      return i >= 0 && j >= 0 && mask[std::size_t(j) * std::size_t(n) + std::size_t(i)] > 0.5f;
    };
    const int w = std::max(1, video.width / 640);
    for (int y = 0; y < video.height; ++y)
      for (int x = 0; x < video.width; ++x)
        if (inside(x, y) &&
            (!inside(x - w, y) || !inside(x + w, y) || !inside(x, y - w) || !inside(x, y + w)))
          blend_pixel(image, x, y, kMaskColour);
  }

  const RenderInputs& in_;
  std::unique_ptr<Rasterizer> raster_;
  uint32_t moving_begin_ = 0, moving_end_ = 0;
};

// ---------------------------------------------------------------------------------------
// Contact sheet
// ---------------------------------------------------------------------------------------

RgbImage contact_sheet(const RenderInputs& in, const std::vector<RgbImage>& thumbs) {
  const int tw = thumbs.front().width, th = thumbs.front().height;
  const int count = int(thumbs.size());
  int columns = int(std::ceil(std::sqrt(count * (16.0 / 9.0) * th / tw)));
  columns = std::clamp(columns, 1, count);
  const int rows = (count + columns - 1) / columns;
  const int gap = 4, header = 2 * kFontLineHeight + 8;
  const FitResult& r = in.result;
  const std::string title = r.video + " (" + r.category + "): cad " + r.cad_id + ", part " +
                            std::to_string(r.part) + ", " + hand_name(r.hand) + " hand, " +
                            std::to_string(r.frames) + " frames";
  // The title at scale 2 where it fits, else at 1, the sheet widened to it where needed.
  const int grid_width = columns * (tw + gap) + gap;
  const int title_scale = text_width(title, 2) + 2 * gap + 4 <= grid_width ? 2 : 1;
  RgbImage sheet = make_image(std::max(grid_width, text_width(title, title_scale) + 2 * gap + 4),
                              header + rows * (th + gap), {40, 40, 40});
  draw_text(sheet, gap + 2, title_scale == 2 ? 6 : 10, title, kWhite, title_scale);
  const int label_scale = tw >= 200 ? 2 : 1;
  for (int i = 0; i < count; ++i) {
    const int x0 = gap + (i % columns) * (tw + gap), y0 = header + (i / columns) * (th + gap);
    const RgbImage& t = thumbs[std::size_t(i)];
    for (int y = 0; y < t.height; ++y)
      std::copy_n(&t.rgb[std::size_t(y) * std::size_t(t.width) * 3], std::size_t(t.width) * 3,
                  &sheet.rgb[(std::size_t(y0 + y) * std::size_t(sheet.width) + x0) * 3]);
    draw_caption(sheet, x0, y0, {std::to_string(i)}, label_scale);
  }
  return sheet;
}

// ---------------------------------------------------------------------------------------
// Top view
// ---------------------------------------------------------------------------------------

constexpr int kTopSize = 900;

RgbImage top_view(const RenderInputs& in, std::size_t t_rep, unsigned threads) {
  const FitResult& r = in.result;
  const Video& video = in.video;
  const double body_scale = video.body.scale_to_cm();
  const uint32_t palm_index = palm_vertex(in);

  // The person: the frame nearest t_rep with both a body and a solved translation.
  auto person_at = [&](std::size_t t) {
    return t < video.humans.size() && video.humans[t] && t < r.human_translation_cm.size() &&
           r.human_translation_cm[t].has_value();
  };
  std::optional<std::size_t> t_person;
  for (std::size_t d = 0; d < video.frame_count() && !t_person; ++d) {
    if (t_rep >= d && person_at(t_rep - d))
      t_person = t_rep - d;
    else if (person_at(t_rep + d))
      t_person = t_rep + d;
  }
  auto body_point = [&](std::size_t t, uint32_t v) {
    const auto& m = video.humans[t]->mesh_vertices.at(v);
    const auto& x = *r.human_translation_cm[t];
    return Vec3d{m[0] * body_scale + x[0], m[1] * body_scale + x[1], m[2] * body_scale + x[2]};
  };

  // Everything in camera coordinates (cm).
  std::vector<float> all = pose_vertices(in.model, result_pose(r, in.model, t_rep));
  const uint32_t object_vertices = uint32_t(in.model.vertices.size());
  RasterModel model{object_vertices, in.model.triangles};
  if (t_person) {
    for (uint32_t v = 0; v < video.humans[*t_person]->mesh_vertices.size(); ++v) {
      const Vec3d p = body_point(*t_person, v);
      all.insert(all.end(), {float(p[0]), float(p[1]), float(p[2])});
    }
    for (const auto& tri : video.body_triangles)
      model.triangles.push_back(
          {tri[0] + object_vertices, tri[1] + object_vertices, tri[2] + object_vertices});
  }
  model.vertex_count = uint32_t(all.size() / 3);
  std::vector<Vec3d> contact_path, palm_path;
  for (std::size_t t = 0; t < r.frames; ++t) {
    contact_path.push_back(pose_vertex(in.model, result_pose(r, in.model, t), r.contact_vertex));
    if (person_at(t)) palm_path.push_back(body_point(t, palm_index));
  }
  const Vec3d fit_centre = r.translation_cm;
  std::optional<Vec3d> true_centre;
  if (video.annotation)
    true_centre =
        Vec3d{video.annotation->translation_m[0] * 100, video.annotation->translation_m[1] * 100,
              video.annotation->translation_m[2] * 100};

  // The view: x to the right, z (depth) upwards, the camera at the origin, 1:1.
  double x_lo = 0, x_hi = 0, z_lo = 0, z_hi = 0, y_lo = std::numeric_limits<double>::infinity();
  auto grow = [&](const Vec3d& p) {
    x_lo = std::min(x_lo, p[0]);
    x_hi = std::max(x_hi, p[0]);
    z_lo = std::min(z_lo, p[2]);
    z_hi = std::max(z_hi, p[2]);
  };
  for (std::size_t i = 0; i < all.size(); i += 3) {
    grow({all[i], all[i + 1], all[i + 2]});
    y_lo = std::min(y_lo, double(all[i + 1]));
  }
  for (const auto& p : contact_path) grow(p);
  for (const auto& p : palm_path) grow(p);
  if (true_centre) grow(*true_centre);
  const double pad = 0.08 * std::max(x_hi - x_lo, z_hi - z_lo) + 10;
  x_lo -= pad, x_hi += pad, z_lo -= pad, z_hi += pad;
  // The data fit below the legend's three rows (data_top), the grid fills the whole frame.
  const int left = 90, right = kTopSize - 20, top = 60, bottom = kTopSize - 70, data_top = top + 96;
  const double k = std::min((right - left) / (x_hi - x_lo), (bottom - data_top) / (z_hi - z_lo));
  const double xc = (x_lo + x_hi) / 2, zc = (z_lo + z_hi) / 2;
  const double cu = (left + right) / 2.0, cv = (data_top + bottom) / 2.0;
  auto u = [&](double x) { return cu + (x - xc) * k; };
  auto v = [&](double z) { return cv - (z - zc) * k; };

  RgbImage image = make_image(kTopSize, kTopSize, kWhite);
  // Grid and its labels.
  const double view_x0 = xc - (cu - left) / k, view_x1 = xc + (right - cu) / k;
  const double view_z0 = zc - (bottom - cv) / k, view_z1 = zc + (cv - top) / k;
  const std::vector<double> grid = nice_ticks(0, std::max(view_x1 - view_x0, view_z1 - view_z0), 8);
  const double step = grid.size() > 1 ? grid[1] - grid[0] : 50.0;
  for (double g = std::ceil(view_x0 / step) * step; g <= view_x1; g += step) {
    draw_line(image, u(g), top, u(g), bottom, {230, 230, 230});
    const std::string label = fmt("%.0f", std::abs(g) < 1e-6 * step ? 0.0 : g);
    draw_text(image, int(u(g)) - text_width(label, 2) / 2, bottom + 8, label, kInk, 2);
  }
  for (double g = std::ceil(view_z0 / step) * step; g <= view_z1; g += step) {
    draw_line(image, left, v(g), right, v(g), {230, 230, 230});
    const std::string label = fmt("%.0f", std::abs(g) < 1e-6 * step ? 0.0 : g);
    draw_text(image, left - 8 - text_width(label, 2), int(v(g)) - 7, label, kInk, 2);
  }
  // The camera's field of view.
  const double half_fov = (video.width / 2.0) / in.focal_x;
  const double z_far = view_z1;
  draw_line(image, u(0), v(0), u(z_far * half_fov), v(z_far), {150, 150, 150}, 1, 6);
  draw_line(image, u(0), v(0), u(-z_far * half_fov), v(z_far), {150, 150, 150}, 1, 6);

  // Object and person, nearest to a viewer above (smallest y) in front, shaded from above.
  {
    const int side = kTopSize;
    const Part& moving = in.model.parts.at(r.part);
    auto scene = std::make_shared<RasterScene>();
    scene->width = scene->height = uint32_t(side);
    scene->models.push_back(model);
    // The moving part alone, for its outline where the rest hides it (a low drawer).
    scene->models.push_back({model.vertex_count,
                             {in.model.triangles.begin() + moving.triangle_begin,
                              in.model.triangles.begin() + moving.triangle_end}});
    std::vector<float> screen(all.size());
    for (std::size_t i = 0; i < all.size(); i += 3) {
      const double depth = 1000.0 + (all[i + 1] - y_lo);  // orthographic: (u z, v z, z), K = 1
      screen[i] = float(u(all[i]) * depth);
      screen[i + 1] = float(v(all[i + 2]) * depth);
      screen[i + 2] = float(depth);
    }
    auto raster = make_cpu_rasterizer(threads);
    raster->set_scene(scene);
    RasterItem item, part_item;
    item.K = part_item.K = {1, 1, 0, 0};
    part_item.model = 1;
    const HardResult hard = raster->render_hard({item, part_item}, screen);
    const Vec3d up{0, 1, 0};
    const std::size_t pixels = std::size_t(side) * std::size_t(side);
    for (std::size_t i = 0; i < pixels; ++i) {
      const int32_t f = hard.face[i];
      if (f < 0) continue;
      const std::size_t face = std::size_t(f);
      const Rgb8 c = face >= in.model.triangles.size()                               ? kPersonColour
                     : (face >= moving.triangle_begin && face < moving.triangle_end) ? kPartColour
                                                                                     : kBaseColour;
      blend_pixel(image, int(i % side), int(i / side),
                  shaded(c, face_shade(all.data(), model.triangles[face], up)));
    }
    const uint8_t* part = &hard.coverage[pixels];
    for (int y = 1; y + 1 < side; ++y)
      for (int x = 1; x + 1 < side; ++x) {
        const std::size_t i = std::size_t(y) * std::size_t(side) + std::size_t(x);
        if (part[i] && (!part[i - 1] || !part[i + 1] || !part[i - std::size_t(side)] ||
                        !part[i + std::size_t(side)]))
          fill_rect(image, x - 1, y - 1, 2, 2, kPartColour);
      }
    if (t_person && video.body_triangles.empty())  // a point cloud: its points
      for (std::size_t i = 3 * std::size_t(object_vertices); i < all.size(); i += 3)
        fill_circle(image, u(all[i]), v(all[i + 2]), 1.5, kPersonColour);
  }
  // Paths over all frames, the representative frame's dots, the centres.
  auto polyline = [&](const std::vector<Vec3d>& path, Rgb8 colour) {
    for (std::size_t i = 0; i + 1 < path.size(); ++i)
      draw_line(image, u(path[i][0]), v(path[i][2]), u(path[i + 1][0]), v(path[i + 1][2]), colour,
                2);
  };
  polyline(palm_path, kPalmColour);
  polyline(contact_path, kContactPath);
  if (t_person) {
    const Vec3d p = body_point(*t_person, palm_index);
    draw_dot(image, u(p[0]), v(p[2]), 6, kPalmColour, kWhite);
  }
  draw_dot(image, u(contact_path[t_rep][0]), v(contact_path[t_rep][2]), 6, kContactColour, kBlack);
  auto cross = [&](const Vec3d& p, Rgb8 colour, bool diagonal) {
    const double x = u(p[0]), y = v(p[2]), s = 8;
    if (diagonal) {
      draw_line(image, x - s, y - s, x + s, y + s, colour, 3);
      draw_line(image, x - s, y + s, x + s, y - s, colour, 3);
    } else {
      draw_line(image, x - s, y, x + s, y, colour, 3);
      draw_line(image, x, y - s, x, y + s, colour, 3);
    }
  };
  if (true_centre) cross(*true_centre, kTrueCentre, false);
  cross(fit_centre, kBlack, true);
  draw_dot(image, u(0), v(0), 6, kBlack, kWhite);
  draw_text(image, int(u(0)) + 12, int(v(0)) - 7, "camera", kInk, 2);

  // Frame, title, axis names, legend.
  draw_line(image, left, top, right, top, kInk);
  draw_line(image, left, bottom, right, bottom, kInk);
  draw_line(image, left, top, left, bottom, kInk);
  draw_line(image, right, top, right, bottom, kInk);
  std::string title = "top view (x-z, from above), object at frame " + std::to_string(t_rep);
  title += t_person ? ", person at frame " + std::to_string(*t_person) : ", no person";
  draw_text(image, left, 14, title, kInk, 2);
  draw_text(image, left, 36, r.video + " (" + r.category + "), grid " + fmt("%g", step) + " cm",
            {110, 110, 110}, 2);
  draw_text(image, (left + right) / 2 - text_width("x (cm)", 2) / 2, bottom + 36, "x (cm)", kInk,
            2);
  int y = (top + bottom) / 2 - 3 * kFontLineHeight * 2;
  for (char c : std::string("z (cm)")) {
    draw_text(image, 12, y, std::string_view(&c, 1), kInk, 2);
    y += kFontLineHeight * 2;
  }
  std::vector<std::vector<LegendEntry>> legend = {
      {{"object", kBaseColour}, {"moving part (outlined)", kPartColour}},
      {{"palm path", kPalmColour}, {"contact path", kContactPath}},
      {{"fitted centre (x)", kBlack}}};
  if (t_person) legend[0].push_back({"person", kPersonColour});
  if (true_centre) legend[2].push_back({"true centre (+)", kTrueCentre});
  int legend_y = top + 6;
  for (const auto& row : legend)
    legend_y += draw_legend_row(image, left + 6, legend_y, row, 2, kInk, kWhite, 0.85) + 4;
  return image;
}

// ---------------------------------------------------------------------------------------
// Plots
// ---------------------------------------------------------------------------------------

std::vector<std::array<double, 2>> frame_bands(std::vector<uint32_t> frames) {
  std::sort(frames.begin(), frames.end());
  std::vector<std::array<double, 2>> bands;
  for (uint32_t f : frames) {
    if (!bands.empty() && bands.back()[1] >= f - 0.5 - 1e-9)
      bands.back()[1] = f + 0.5;
    else
      bands.push_back({f - 0.5, f + 0.5});
  }
  return bands;
}

RgbImage motion_plot(const RenderInputs& in) {
  const FitResult& r = in.result;
  Plot plot;
  plot.title = "part motion: " + r.video + " (" + r.category + "), cad " + r.cad_id + " part " +
               std::to_string(r.part);
  plot.x_label = "frame";
  plot.y_label = r.motion_unit;
  std::vector<double> frames(r.frames);
  for (std::size_t t = 0; t < frames.size(); ++t) frames[t] = double(t);
  plot.series.push_back({"fit", frames, r.part_motion, kPartColour, true, 0});
  if (in.video.part_motion)  // dashed, on top: the fit shows through where they agree; small
    // dots so that a single frame, or values along the frame, are seen too
    plot.series.push_back({"ground truth (jointstate.txt)",
                           frames,
                           *in.video.part_motion,
                           {40, 40, 40},
                           true,
                           8,
                           2.0});
  else
    plot.note = "no ground truth (no jointstate.txt)";
  plot.x_bands = frame_bands(r.interaction_frames);
  plot.x_range = std::array<double, 2>{-0.5, r.frames - 0.5};
  plot.integer_x = true;
  plot.band_label = "interaction frames";
  return draw_plot(plot);
}

RgbImage energy_plot(const RenderInputs& in) {
  const FitResult& r = in.result;
  Plot plot;
  plot.title = "selection energy per iteration: " + r.video + " (cad " + r.cad_id + ", part " +
               std::to_string(r.part) + ")";
  plot.x_label = "iteration";
  plot.y_label = "energy";
  plot.log_y = true;
  std::vector<double> x(r.energy_curve.size());
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = double(i);
  plot.series.push_back({"chosen combination", x, r.energy_curve, kBaseColour, false, 0});
  if (r.energy_curve.empty())
    plot.note = "no energy curve in result.json";
  else if (!std::any_of(r.energy_curve.begin(), r.energy_curve.end(),
                        [](double e) { return std::isfinite(e); }))
    plot.note = "no finite values in result.json's energy curve";
  if (x.size() > 1) plot.x_range = std::array<double, 2>{0.0, x.back()};
  plot.integer_x = true;
  return draw_plot(plot);
}

// ---------------------------------------------------------------------------------------
// video.mp4
// ---------------------------------------------------------------------------------------

std::optional<fs::path> find_on_path(const std::string& name) {
  if (name.find('/') != std::string::npos)
    return ::access(name.c_str(), X_OK) == 0 ? std::optional<fs::path>(name) : std::nullopt;
  const char* path = std::getenv("PATH");
  if (path == nullptr) return std::nullopt;
  std::string dirs = path;
  std::size_t start = 0;
  while (start <= dirs.size()) {
    std::size_t end = dirs.find(':', start);
    if (end == std::string::npos) end = dirs.size();
    const fs::path candidate = fs::path(end > start ? dirs.substr(start, end - start) : ".") / name;
    std::error_code ec;
    if (fs::is_regular_file(candidate, ec) && ::access(candidate.c_str(), X_OK) == 0)
      return candidate;
    start = end + 1;
  }
  return std::nullopt;
}

// Runs argv in its own process group with stdin from /dev/null and stdout + stderr into
// `log`, killing the group after timeout_s seconds; "" when it exited with status 0, else
// what went wrong ("exit status N", "killed by signal N", "timed out after S s, killed",
// "cannot start (...)"). *retry: whether another encoder is worth a try (not after a
// timeout). When *stop is set while it runs, the group is killed and interrupted_error()
// thrown once it has ended.
std::string run_program(const std::vector<std::string>& argv, const fs::path& log, double timeout_s,
                        const std::atomic<bool>* stop, bool* retry) {
  *retry = true;
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attributes, 0);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0], &actions, &attributes, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attributes);
  if (rc != 0) return "cannot start (" + std::string(std::strerror(rc)) + ")";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  bool timed_out = false, stopped = false;
  for (;;) {
    const pid_t done = ::waitpid(pid, &status, timed_out || stopped ? 0 : WNOHANG);
    if (done == pid) break;
    if (done < 0 && errno != EINTR)
      return "cannot wait for it (" + std::string(std::strerror(errno)) + ")";
    if (done != 0) continue;
    // It runs in its own process group (a terminal's Ctrl-C does not reach it): the group
    // is killed here, a wrapper script's children too.
    if (stop != nullptr && stop->load()) {
      ::kill(-pid, SIGKILL);
      stopped = true;
    } else if (std::chrono::steady_clock::now() >= deadline) {
      ::kill(-pid, SIGKILL);
      timed_out = true;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  if (stopped) throw interrupted_error();
  if (timed_out) {
    *retry = false;
    return "timed out after " + fmt("%g", timeout_s) + " s, killed";
  }
  if (WIFEXITED(status))
    return WEXITSTATUS(status) == 0 ? "" : "exit status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return "killed by signal " + std::to_string(WTERMSIG(status));
  return "wait status " + std::to_string(status);
}

std::string last_line(const fs::path& path) {
  std::string text;
  try {
    text = read_file(path, 1 << 20);
  } catch (const Error&) {
    return "";
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  if (text.empty()) return "";
  const std::size_t nl = text.rfind('\n');
  return quote_excerpt(nl == std::string::npos ? text : text.substr(nl + 1), 120);
}

// write_video_mp4 of `frames` frames; *missing: ffmpeg was not found.
std::string encode_video(const fs::path& out_dir, const RenderOptions& options, std::size_t frames,
                         bool* missing) {
  const std::string program = options.ffmpeg.empty() ? "ffmpeg" : options.ffmpeg;
  const std::optional<fs::path> ffmpeg = find_on_path(program);
  *missing = !ffmpeg;
  if (!ffmpeg)
    return program +
           " not found on PATH: no video.mp4 (install ffmpeg, the Debian package, for one)";
  std::string pattern;  // image2 pattern: a literal '%' doubled
  for (char c : (out_dir / "frame_%04d.png").string()) {
    if (c == '%') pattern += '%';
    pattern += c;
  }
  pattern.replace(pattern.rfind("%%04d"), 5, "%04d");
  const std::string tag = std::to_string(::getpid());
  const fs::path tmp = out_dir / (".video.tmp." + tag + ".mp4");
  const fs::path log = out_dir / (".ffmpeg.tmp." + tag + ".log");
  const double timeout_s =
      options.ffmpeg_timeout_s > 0 ? options.ffmpeg_timeout_s : 60.0 + 10.0 * double(frames);
  std::string outcome, why;
  std::error_code ec;
  try {
    // libx264 where ffmpeg has it, else its built-in MPEG-4 encoder.
    for (const char* codec : {"libx264", "mpeg4"}) {
      // A stop request (the signal may have reached ffmpeg too and ended it) is not
      // worth another encoder.
      if (options.stop != nullptr && options.stop->load()) throw interrupted_error();
      bool retry = true;
      outcome = run_program({ffmpeg->string(),
                             "-nostdin",
                             "-y",
                             "-loglevel",
                             "error",
                             "-framerate",
                             fmt("%g", options.fps),
                             "-start_number",
                             "0",
                             "-i",
                             pattern,
                             "-vf",
                             "pad=ceil(iw/2)*2:ceil(ih/2)*2,format=yuv420p",
                             "-c:v",
                             codec,
                             "-q:v",
                             "3",
                             "-movflags",
                             "+faststart",
                             tmp.string()},
                            log, timeout_s, options.stop, &retry);
      if (outcome.empty()) break;
      why = last_line(log);
      if (!retry) break;
    }
  } catch (...) {  // interrupted: nothing of it left
    fs::remove(log, ec);
    fs::remove(tmp, ec);
    throw;
  }
  fs::remove(log, ec);
  if (!outcome.empty() || !fs::is_regular_file(tmp, ec)) {
    fs::remove(tmp, ec);
    return ffmpeg->string() + " failed (" + (outcome.empty() ? "no output file" : outcome) +
           (why.empty() ? "" : ", " + why) + "): no video.mp4";
  }
  fs::rename(tmp, out_dir / "video.mp4", ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw bad_input((out_dir / "video.mp4").string() + ": cannot rename into place (" +
                    ec.message() + ")");
  }
  return "";
}

}  // namespace

std::string write_video_mp4(const fs::path& out_dir, const RenderOptions& options) {
  std::size_t frames = 0;
  std::error_code ec;
  while (fs::is_regular_file(out_dir / frame_name(frames), ec)) ++frames;
  bool missing = false;
  return encode_video(out_dir, options, frames, &missing);
}

namespace {

// Frame files of an earlier run that this one does not write (frame_NNNN.png, NNNN >= T).
void remove_stale_frames(const fs::path& out_dir, std::size_t frames) {
  for (const fs::path& p : list_files(out_dir, ".png")) {
    const std::string name = p.filename().string();
    if (name.size() < 14 || name.size() > 19 || name.rfind("frame_", 0) != 0) continue;
    const std::string digits = name.substr(6, name.size() - 10);
    if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
      continue;
    const std::size_t n = std::stoul(digits);
    if (n >= frames && name == frame_name(n)) {
      std::error_code ec;
      fs::remove(p, ec);
    }
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Inputs
// ---------------------------------------------------------------------------------------

ObjectPose result_pose(const FitResult& result, const ArticulatedModel& model, std::size_t frame) {
  ObjectPose pose;
  pose.r6 = rotation_6d_from_matrix(result.rotation);
  pose.x = result.translation_cm;
  pose.s = result.scale;
  pose.theta.assign(model.movable_count(), 0.0);
  const double m = result.part_motion.at(frame);
  pose.theta.at(result.part) =
      model.joints.at(result.part).type == JointType::Revolute ? m * kPi / 180.0 : m;
  return pose;
}

void check_render_inputs(RenderInputs& in) {
  const FitResult& r = in.result;
  const std::string where = in.result_path.string() + ": ";
  const std::string model_name = r.category + "/" + r.cad_id;
  if (r.video != in.video.name)
    throw bad_input(where + "the fit of video '" + r.video + "', but " + in.video.dir.string() +
                    " is video '" + in.video.name + "'");
  if (r.frames != in.video.frame_count())
    throw bad_input(where + std::to_string(r.frames) + " frames, but the video " +
                    in.video.dir.string() + " has " + std::to_string(in.video.frame_count()));
  if (r.frames == 0) throw bad_input(where + "no frames");
  if (r.part_motion.size() != r.frames)
    throw bad_input(where + std::to_string(r.part_motion.size()) + " part_motion values for " +
                    std::to_string(r.frames) + " frames");
  if (!r.human_translation_cm.empty() && r.human_translation_cm.size() != r.frames)
    throw bad_input(where + std::to_string(r.human_translation_cm.size()) +
                    " human translations for " + std::to_string(r.frames) + " frames");
  if (r.part >= in.model.movable_count())
    throw bad_input(where + "part " + std::to_string(r.part) + ", but CAD model " + model_name +
                    " has " + std::to_string(in.model.movable_count()) + " movable parts");
  if (r.contact_vertex >= in.model.vertices.size())
    throw bad_input(where + "contact vertex " + std::to_string(r.contact_vertex) +
                    ", but CAD model " + model_name + " has " +
                    std::to_string(in.model.vertices.size()) + " vertices");
  const std::string unit = is_revolute(in) ? "deg" : "cm";
  if (r.motion_unit != unit)
    throw bad_input(where + "motion_unit '" + r.motion_unit + "', but part " +
                    std::to_string(r.part) + " of " + model_name + " is " +
                    (unit == "deg" ? "revolute (deg)" : "prismatic (cm)"));
  bool finite = finite_all(r.translation_cm) && finite_all(r.scale) && finite_all(r.part_motion);
  for (const auto& row : r.rotation) finite = finite && finite_all(row);
  if (!finite) throw bad_input(where + "non-finite rotation, translation, scale or part motion");
  if (in.video.mask_size <= 0 || in.video.masks.size() != r.frames)
    throw bad_input(in.video.dir.string() + ": no masks");
  if (const auto focal = in.video.focal()) {
    in.focal_x = (*focal)[0];
    in.focal_y = (*focal)[1];
  } else {
    nlohmann::json settings;
    try {
      settings = nlohmann::json::parse(r.settings_json);
    } catch (const nlohmann::json::exception&) {
      throw bad_input(where + "settings is not valid JSON");
    }
    const auto it = settings.is_object() ? settings.find("focal_px") : settings.end();
    if (!settings.is_object() || it == settings.end() || !it->is_number())
      throw bad_input(where + "no focal length: " + (in.video.dir / "3d_info.txt").string() +
                      " is absent and settings has no focal_px");
    in.focal_x = in.focal_y = it->get<double>();
    const auto fy = settings.find("focal_py");  // where a fit records fy apart from fx
    if (fy != settings.end() && fy->is_number()) in.focal_y = fy->get<double>();
  }
  for (const double f : {in.focal_x, in.focal_y})
    if (!(f > 0) || !std::isfinite(f))
      throw bad_input(where + "focal length " + fmt("%g", f) + " is not positive");
}

RenderInputs load_render_inputs(const fs::path& result_path, const fs::path& video_dir,
                                const fs::path& cad_root) {
  RenderInputs in;
  std::error_code ec;
  in.result_path = fs::is_directory(result_path, ec) ? result_path / "result.json" : result_path;
  in.result = read_result(in.result_path);
  in.video = load_video(video_dir);
  require_directory(cad_root);
  in.model = read_cad_model(cad_root, in.result.category, in.result.cad_id);
  check_render_inputs(in);
  return in;
}

// ---------------------------------------------------------------------------------------
// Everything
// ---------------------------------------------------------------------------------------

RgbImage render_frame_overlay(const RenderInputs& inputs, std::size_t frame, const RgbImage& image,
                              bool annotate) {
  const OverlayRenderer renderer(inputs, 0);
  RgbImage out = renderer.overlay(frame, image);
  if (annotate) renderer.annotate(out, frame);
  return out;
}

RenderSummary render_result(const RenderInputs& in, const fs::path& out_dir,
                            const RenderOptions& options) {
  const std::size_t frames = in.result.frames;
  std::error_code ec;
  const bool created = !fs::exists(out_dir, ec);
  fs::create_directories(out_dir, ec);
  if (ec) throw bad_input(out_dir.string() + ": cannot create directory (" + ec.message() + ")");
  // Everything is written into a hidden staging folder inside out_dir and moved into place
  // only when all of it was written: a failure leaves out_dir as it was.
  static std::atomic<unsigned> renders{0};
  const fs::path staging = out_dir / (".render.tmp." + std::to_string(::getpid()) + "." +
                                      std::to_string(renders.fetch_add(1)));
  fs::create_directory(staging, ec);
  if (ec) throw bad_input(staging.string() + ": cannot create directory (" + ec.message() + ")");
  RenderSummary summary;
  std::vector<std::string> names;
  bool missing_ffmpeg = false;
  // PNG encoding (single-threaded) runs beside the rendering of the next picture.
  std::future<void> pending;
  auto write = [&](const std::string& name, RgbImage image) {
    if (pending.valid()) pending.get();
    names.push_back(name);
    pending = std::async(std::launch::async, [path = staging / name, png = std::move(image)] {
      write_png_atomic(path, png);
    });
  };
  try {
    const OverlayRenderer renderer(in, options.threads);
    const int factor = std::max(
        1, (in.video.width + options.thumbnail_width - 1) / std::max(options.thumbnail_width, 1));
    std::vector<RgbImage> thumbs;
    auto check_stop = [&] {
      if (options.stop != nullptr && options.stop->load()) throw interrupted_error();
    };
    for (std::size_t t = 0; t < frames; ++t) {
      check_stop();
      RgbImage image = renderer.overlay(t, read_rgb_image(in.video.frames.at(t).image));
      thumbs.push_back(downscale(image, factor));
      if (options.annotate) renderer.annotate(image, t);
      write(frame_name(t), std::move(image));
    }
    write("contact_sheet.png", contact_sheet(in, thumbs));
    thumbs.clear();
    for (std::size_t t = 1; t < frames; ++t)
      if (std::abs(in.result.part_motion[t]) >
          std::abs(in.result.part_motion[summary.representative_frame]))
        summary.representative_frame = t;
    write("top_view.png", top_view(in, summary.representative_frame, options.threads));
    write("motion.png", motion_plot(in));
    write("energy.png", energy_plot(in));
    pending.get();
    check_stop();
    if (options.video) {
      summary.notice = encode_video(staging, options, frames, &missing_ffmpeg);
      summary.mp4 = summary.notice.empty();
      if (summary.mp4) names.push_back("video.mp4");
    }
    // A folder where a picture goes would stop the moves half-way: refuse it before any.
    for (const std::string& name : names)
      if (fs::is_directory(fs::symlink_status(out_dir / name, ec)))
        throw bad_input((out_dir / name).string() + ": is a directory, cannot replace it");
  } catch (...) {
    // A frame that cannot be read or a file that cannot be written: out_dir unchanged.
    if (pending.valid()) pending.wait();
    fs::remove_all(staging, ec);
    if (created) fs::remove(out_dir, ec);  // only if empty
    throw;
  }
  for (const std::string& name : names) {
    summary.files.push_back(out_dir / name);
    fs::rename(staging / name, summary.files.back(), ec);
    if (ec) {
      // Rare (a rename within one file system failing): the files moved so far stay new,
      // the rest old; the message says so.
      const std::string why = ec.message();
      std::error_code ignored;
      fs::remove_all(staging, ignored);
      throw bad_input(summary.files.back().string() + ": cannot move into place (" + why +
                      "); the pictures before it in " + out_dir.string() +
                      " are this render's, the rest an earlier one's");
    }
  }
  fs::remove_all(staging, ec);
  remove_stale_frames(out_dir, frames);
  if (!summary.mp4) fs::remove(out_dir / "video.mp4", ec);  // an earlier run's, now out of date
  sync_directory(out_dir);
  // The same missing ffmpeg is worth one notice per process, not one per video.
  static std::atomic<bool> told_missing{false};
  if (missing_ffmpeg && told_missing.exchange(true)) summary.notice.clear();
  return summary;
}

}  // namespace hoifit
