// hoifit: pictures of a fit (`hoifit render`): what a person looks at to judge a result.
//
// render_result writes, into one folder (every file written atomically):
//   frame_NNNN.png     per frame t (NNNN = t, 0-based): the video frame with the fitted
//                      object over it (Lambert-shaded on face normals with the light at the
//                      camera, 60 % opaque; the moving part orange, the rest purple), the
//                      target mask's outline (green), the person's palm (magenta dot, the
//                      palm vertex of the chosen hand in smplv2d) and the object's contact
//                      vertex (cyan dot), joined by a line on interaction frames; a caption
//                      (video, frame, part motion against the ground truth) and a legend;
//   contact_sheet.png  every frame's overlay, downscaled, in a grid, numbered;
//   top_view.png       the scene seen from above (orthographic onto the camera's x-z plane,
//                      the camera at the bottom looking up the image): the object posed at
//                      the frame of largest part motion, the person's scaled body mesh
//                      moved by its solved translation (REFERENCE.md §2) at the nearest frame
//                      that has one, the paths of the contact vertex and of the palm over all
//                      frames, the fitted and the true object centre, the camera's field of
//                      view and a 1:1 grid in cm;
//   motion.png         the part motion per frame (deg or cm) against jointstate.txt when the
//                      video has one, interaction frames shaded;
//   energy.png         the chosen combination's selection energy per iteration (log scale
//                      when every value is positive);
//   video.mp4          the frames at RenderOptions::fps, when `ffmpeg` is on PATH; without
//                      it a one-line notice says so (RenderSummary::notice) and nothing fails.
//
// Geometry (REFERENCE.md §2, §3): the object is posed with pose_vertices (result_pose) and
// projected as the fit's camera (make_video_problem) projects it: (fx, fy) = the video's
// focal lengths (3d_info.txt) or, without one, the result's settings.focal_px (and
// settings.focal_py where present, else fy = fx), and (cx, cy) = the frame centre, in
// full-resolution pixels. The top view's field of view is the horizontal one (W / 2 / fx).
// The masks cover the frame padded to a centred square of side max(W, H): frame pixel
// (x, y) lies in mask pixel ((x + (side - W) / 2) / k, (y + (side - H) / 2) / k),
// k = side / mask size.
//
// Drawing is done here, on RgbImage (video.hpp), with a 5x7 bitmap font of ASCII 32..126
// (descenders two rows lower), and PNGs are encoded with stb_image_write: no external
// plotting.
#pragma once
#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hoifit/model.hpp"
#include "hoifit/pose.hpp"
#include "hoifit/result.hpp"
#include "hoifit/video.hpp"

namespace hoifit {

// ---------------------------------------------------------------------------------------
// Drawing (clipped to the image; coordinates in pixels, (0, 0) the top-left corner)
// ---------------------------------------------------------------------------------------

struct Rgb8 {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb8&) const = default;
};

RgbImage make_image(int width, int height, Rgb8 fill);
Rgb8 pixel(const RgbImage& image, int x, int y);  // (0, 0, 0) outside the image
// alpha in [0, 1]: 1 replaces the pixel, 0 keeps it.
void blend_pixel(RgbImage& image, int x, int y, Rgb8 colour, double alpha = 1.0);
void fill_rect(RgbImage& image, int x, int y, int width, int height, Rgb8 colour,
               double alpha = 1.0);
// A line `thickness` pixels wide; dash > 0 draws dash pixels on, dash pixels off.
void draw_line(RgbImage& image, double x0, double y0, double x1, double y1, Rgb8 colour,
               int thickness = 1, int dash = 0);
// The pixels whose centres lie within `radius` of (cx, cy).
void fill_circle(RgbImage& image, double cx, double cy, double radius, Rgb8 colour);
// A dot of `colour` with a ring of `ring` around it (the markers of the overlays).
void draw_dot(RgbImage& image, double cx, double cy, double radius, Rgb8 colour, Rgb8 ring);

// The bitmap font: each glyph is 5 x 7 font pixels (g, j, p, q, y and ',' reach 2 rows
// below), advanced by 6; a line is kFontLineHeight high. `scale` multiplies everything.
// Characters outside ASCII 32..126 are drawn as '?'.
inline constexpr int kFontAdvance = 6, kFontLineHeight = 11;
int text_width(std::string_view text, int scale = 1);
void draw_text(RgbImage& image, int x, int y, std::string_view text, Rgb8 colour, int scale = 1);

// Box-filter downscale by an integer factor (>= 1); the size is rounded up.
RgbImage downscale(const RgbImage& image, int factor);

// PNG (8-bit RGB) in memory, and written with write_file_atomic.
std::string encode_png(const RgbImage& image);
void write_png_atomic(const std::filesystem::path& path, const RgbImage& image);

// ---------------------------------------------------------------------------------------
// Plots
// ---------------------------------------------------------------------------------------

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;  // equal lengths; a non-finite y breaks the line
  Rgb8 colour;
  bool markers = false;  // a dot at every point
  int dash = 0;          // dashed line (draw_line's dash)
  double marker_radius = 3.5;
};

struct Plot {
  std::string title, x_label, y_label;
  std::vector<PlotSeries> series;
  // Shaded ranges of x (e.g. the interaction frames), listed in the legend as band_label.
  std::vector<std::array<double, 2>> x_bands;
  std::string band_label;
  std::string note;    // a line under the legend (e.g. "no ground truth")
  bool log_y = false;  // used only when every finite y is > 0
  // The x axis spans exactly this range (ticks inside it); nullopt: the data's range
  // widened to round ticks.
  std::optional<std::array<double, 2>> x_range;
  bool integer_x = false;  // x ticks at whole numbers only (frames, iterations)
  int width = 960, height = 540;
};

// Axes, grid, ticks with numbers, axis labels, title and a legend (in the corner of the
// plot area that hides the fewest data points), drawn with the font. A linear y axis (and
// an x axis without x_range) reaches 3 % beyond its outer ticks, so that values on them lie
// inside the frame. Non-finite values are left out, and values beyond +-1e300 are drawn
// at +-1e300; when the series have points but none finite, the note (if empty) says "no
// finite values".
RgbImage draw_plot(const Plot& plot);

// Round tick positions ("nice" steps 1, 2, 5 x 10^k) covering [lo, hi], about `target` of
// them: the first is the largest multiple of the step <= lo, the last the smallest >= hi.
// lo and hi are clamped to +-1e300; a range below 1e-9 of their magnitude counts as one
// value (widened by 10 % of it, at least 1).
std::vector<double> nice_ticks(double lo, double hi, int target = 6);

// ---------------------------------------------------------------------------------------
// Rendering a fit
// ---------------------------------------------------------------------------------------

struct RenderInputs {
  std::filesystem::path result_path;  // for messages
  FitResult result;
  Video video;
  ArticulatedModel model;  // the chosen CAD model
  double focal_x = 0, focal_y = 0;  // fx, fy (full-resolution pixels)
};

// Reads result.json (result_path may be the file or the folder holding it), the video
// folder and CAD_ROOT/<category>/<cad_id>, and checks them (check_render_inputs). Errors
// are Error (BadInput) "<path>: <problem>", thrown before anything is written.
RenderInputs load_render_inputs(const std::filesystem::path& result_path,
                                const std::filesystem::path& video_dir,
                                const std::filesystem::path& cad_root);

// Checks that the result fits the video and the model (the video's name, frame counts, the
// part, the contact vertex, the motion unit, finite numbers, masks) and sets inputs.focal_x
// and focal_y: the video's focal(), or the result's settings "focal_px" (and "focal_py"
// where present, else fy = fx). Error (BadInput) "<result path>: <problem>".
void check_render_inputs(RenderInputs& inputs);

// The object pose of frame t: r6 from result.rotation, x = translation_cm, s = scale, the
// chosen part's theta = part_motion[t] (degrees -> radians for a revolute joint, cm for a
// prismatic one), the other parts 0.
ObjectPose result_pose(const FitResult& result, const ArticulatedModel& model, std::size_t frame);

struct RenderOptions {
  double fps = 3.0;           // of video.mp4 (D3D-HOI frames are 3 fps)
  bool video = true;          // false: no video.mp4 and no notice
  bool annotate = true;       // captions and legends on the frames
  int thumbnail_width = 320;  // contact sheet: thumbnails at most this wide
  std::string ffmpeg;         // the ffmpeg to run; empty: "ffmpeg" looked up on PATH
  // ffmpeg is killed (with its process group) after this many seconds; 0: 60 s + 10 s per
  // frame, generous for a video that normally encodes in a second or two.
  double ffmpeg_timeout_s = 0;
  unsigned threads = 0;       // rasteriser threads (0: all)
  // Set (by a signal handler): interrupted_error() before the next picture, or at once
  // while ffmpeg runs (it is killed with its process group); out_dir is left as it was.
  const std::atomic<bool>* stop = nullptr;
};

struct RenderSummary {
  std::vector<std::filesystem::path> files;  // everything written, in order
  std::size_t representative_frame = 0;      // the top view's frame
  bool mp4 = false;                          // video.mp4 written
  // One line when video.mp4 was not written. "ffmpeg not found" is said by the first render
  // of a process only (a batch of renders says it once); the others leave it empty.
  std::string notice;
};

// Writes the pictures listed at the top of this file into out_dir (created if needed), all
// or nothing: everything (video.mp4 included) is written into a hidden staging folder
// out_dir/.render.tmp.<pid>.<n>, and only when all of it was written are the files moved
// into out_dir, replacing an earlier run's. Frame files frame_NNNN.png of an earlier run
// with more frames, and an earlier video.mp4 when no new one is written, are then removed.
// When a frame cannot be read or a file cannot be written, the staging folder is removed
// (and out_dir, if this call created it) and the error thrown: out_dir holds exactly what
// it held before. (Files other than the pictures in out_dir are never touched.) Only a
// rename failing during the final moves (rare: they stay within one file system) leaves
// out_dir part new, part old; its error says so.
RenderSummary render_result(const RenderInputs& inputs, const std::filesystem::path& out_dir,
                            const RenderOptions& options = {});

// Encodes out_dir/frame_%04d.png (from frame_0000.png on) into out_dir/video.mp4 at
// options.fps with options.ffmpeg (or `ffmpeg` on PATH): H.264 (libx264), or ffmpeg's own
// MPEG-4 encoder where it lacks libx264, written under a temporary name and renamed into
// place. Returns "" when written, else the one-line reason (ffmpeg not found, or failed:
// its exit status, the signal that killed it or the timeout (RenderOptions::
// ffmpeg_timeout_s), and its last line of output); nothing is left behind then.
std::string write_video_mp4(const std::filesystem::path& out_dir, const RenderOptions& options);

// The overlay of one frame onto `frame` (the video's frame t), as frame_NNNN.png holds it.
RgbImage render_frame_overlay(const RenderInputs& inputs, std::size_t frame, const RgbImage& image,
                              bool annotate = true);

// The colours of the pictures (the tests look for them).
inline constexpr Rgb8 kBaseColour{150, 80, 230}, kPartColour{255, 140, 30}, kMaskColour{0, 215, 60},
    kPalmColour{235, 30, 200}, kContactColour{0, 225, 255}, kPersonColour{150, 150, 175};

}  // namespace hoifit
