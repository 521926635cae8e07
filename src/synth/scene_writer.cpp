// Synthetic scenes: writing a video folder and a whole data set (synth.hpp).
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <system_error>

#include "hoifit/cad.hpp"
#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/npy.hpp"
#include "hoifit/obj.hpp"
#include "hoifit/raster.hpp"
#include "hoifit/synth.hpp"
#include "hoifit/synth_cad.hpp"
#include "hoifit/version.hpp"
#include "hoifit/video.hpp"
#include "io/image.hpp"
#include "synth/random.hpp"

namespace fs = std::filesystem;

namespace hoifit {
using synth::Random;

namespace {

constexpr double kPi = 3.14159265358979323846;

void make_dirs(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw bad_input(dir.string() + ": cannot create directory (" + ec.message() + ")");
}

std::string frame_stem(std::size_t t) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%04zu", t);
  return buffer;
}

// Writes an 8-bit RGB JPEG atomically: to a temporary name in the same folder (ending in
// .jpg, so that the writer picks the format), then renamed over `path`.
void write_jpeg_atomic(const fs::path& path, int width, int height,
                       const std::vector<uint8_t>& rgb) {
  const fs::path tmp = path.parent_path() / ("." + path.filename().string() + ".tmp." +
                                             std::to_string(getpid()) + ".jpg");
  try {
    image::write_jpeg(tmp, width, height, rgb);
  } catch (const Error& e) {
    // Named by the file asked for; the writer's message names the temporary one.
    std::error_code ec;
    fs::remove(tmp, ec);
    throw Error(e.kind(), path.string() + ": cannot write (" + e.what() + ")");
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw bad_input(path.string() + ": cannot rename into place (" + ec.message() + ")");
  }
}

// 3d_info.txt: 3 header lines, then the 11 value lines parse_3d_info reads.
std::string info_text(const SynthScene& scene, const std::string& cad_id) {
  std::string text;
  char line[1200];  // three "%.9f" of any double fit
  auto add = [&](const char* format, auto... values) {
    std::snprintf(line, sizeof line, format, values...);
    text += line;
  };
  add("# hoifit synthetic video %s (%s)\n", scene.video_name.c_str(), scene.category.c_str());
  add("# lines 4-6: pitch yaw roll (rad); 7-9: translation (m); 10: dimensions (cm)\n");
  add("# 11: CAD id; 12: part id; 13-14: focal length fx fy (px)\n");
  add("pitch: %.9f\n", scene.pitch);
  add("yaw: %.9f\n", scene.yaw);
  add("roll: %.9f\n", scene.roll);
  for (int a = 0; a < 3; ++a) add("translation: %.9f\n", scene.pose.x[a] / 100.0);
  add("dimensions: %.9f %.9f %.9f\n", scene.dimensions_cm[0], scene.dimensions_cm[1],
      scene.dimensions_cm[2]);
  add("cad: %s\n", cad_id.c_str());
  add("part: %u\n", scene.part);
  add("fx: %.9f\n", scene.focal);
  add("fy: %.9f\n", scene.focal);
  return text;
}

// Flips each pixel of the mask's boundary (a pixel with a 4-neighbour of the other value)
// with the given probability; decided on the unchanged mask, in row-major order.
std::vector<uint8_t> flip_boundary(const std::vector<uint8_t>& mask, int size, double p,
                                   Random& rng) {
  std::vector<uint8_t> out = mask;
  if (p <= 0) return out;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const uint8_t v = mask[std::size_t(y) * size + x];
      const bool boundary = (x > 0 && mask[std::size_t(y) * size + x - 1] != v) ||
                            (x + 1 < size && mask[std::size_t(y) * size + x + 1] != v) ||
                            (y > 0 && mask[std::size_t(y - 1) * size + x] != v) ||
                            (y + 1 < size && mask[std::size_t(y + 1) * size + x] != v);
      if (boundary && rng.uniform() < p) out[std::size_t(y) * size + x] = uint8_t(1 - v);
    }
  return out;
}

struct Rgb {
  double r, g, b;
};

// write_synth_video's files, into the (new, empty) folder dir.
void write_video_files(const fs::path& dir, const ArticulatedModel& model, const SynthScene& scene,
                       const Mannequin& mannequin, unsigned threads) {
  for (const char* sub : {"frames", "gt_mask", "smplv2d", "smplmesh", "joints3d"})
    make_dirs(dir / sub);
  const std::size_t frames = scene.motion.size();
  const bool revolute = model.joints.at(scene.part).type == JointType::Revolute;

  write_file_atomic(dir / "3d_info.txt",
                    info_text(scene, synth_cad_numeric_id(scene.category, scene.model_index)));
  std::string joint_text;
  for (const double m : scene.motion) {
    char line[512];
    std::snprintf(line, sizeof line, "%.6f\n", revolute ? m * 180.0 / kPi : m);
    joint_text += line;
  }
  write_file_atomic(dir / "jointstate.txt", joint_text);
  // The height a fit assumes (the reference's 175 cm), not the drawn person's: the mesh in
  // smplmesh/ is in reference units (1.709 tall) whatever the person's height, as EFT's, so
  // the true height here would hand the fit the person's metric size and depth.
  write_file_atomic(dir / "body.json", mannequin.body_json(kAssumedPersonHeightCm));

  // Two renderer scenes: the object alone at mask size, object + person at frame size.
  const uint32_t object_vertices = uint32_t(model.vertices.size());
  const uint32_t object_triangles = uint32_t(model.triangles.size());
  auto mask_scene = std::make_shared<RasterScene>();
  mask_scene->width = mask_scene->height = kSynthMaskSize;
  mask_scene->models.push_back({object_vertices, model.triangles});
  auto frame_scene = std::make_shared<RasterScene>();
  frame_scene->width = kSynthWidth;
  frame_scene->height = kSynthHeight;
  const SimpleMesh table = synth_table_mesh(model, scene);
  const uint32_t person_triangles = uint32_t(mannequin.triangles().size());
  RasterModel both{object_vertices + mannequin.vertex_count() + uint32_t(table.vertices.size()),
                   model.triangles};
  for (const auto& tri : mannequin.triangles())
    both.triangles.push_back({tri[0] + object_vertices, tri[1] + object_vertices,
                              tri[2] + object_vertices});
  const uint32_t table_base = object_vertices + mannequin.vertex_count();
  for (const auto& tri : table.triangles)
    both.triangles.push_back({tri[0] + table_base, tri[1] + table_base, tri[2] + table_base});
  frame_scene->models.push_back(std::move(both));
  auto mask_raster = make_cpu_rasterizer(threads);
  auto frame_raster = make_cpu_rasterizer(threads);
  mask_raster->set_scene(mask_scene);
  frame_raster->set_scene(frame_scene);

  const float f = float(scene.focal), cx = kSynthWidth / 2.0f, cy = kSynthHeight / 2.0f;
  const MaskSquare square = mask_square(kSynthWidth, kSynthHeight, kSynthMaskSize);
  const float down = float(square.factor);            // 5
  const float row_offset = float(square.row_offset);  // 280
  RasterItem mask_item;
  mask_item.K = {f / down, f / down, (cx + float(square.col_offset)) / down,
                 (cy + row_offset) / down};
  RasterItem frame_item;
  frame_item.K = {f, f, cx, cy};

  // Deterministic noise (d3d preset): Gaussian 2D vertex noise, and boundary flips of the
  // masks from a second stream, so that each depends on its own seed only.
  Random vertex_noise(scene.noise_seed), mask_noise(scene.noise_seed ^ 0x6D61736B6E6F6973ull);
  auto gaussian = [&vertex_noise]() { return vertex_noise.normal(); };
  const double noise_px = scene.vertex_noise_px;

  const Rgb background{235, 235, 232}, base_colour{196, 170, 130}, part_colour{170, 110, 80},
      person_colour{95, 130, 200}, table_colour{185, 180, 170};
  const auto& moving = model.parts.at(scene.part);

  for (std::size_t t = 0; t < frames; ++t) {
    const std::string stem = frame_stem(t);
    const std::vector<float> object = pose_vertices(model, synth_object_pose(model, scene, t));
    const PersonFrame person = mannequin.pose(synth_person_pose(model, scene, t));

    // gt_mask: the object's hard silhouette.
    const HardResult mask = mask_raster->render_hard({mask_item}, object);
    const std::vector<uint8_t> noisy_mask =
        flip_boundary(mask.coverage, kSynthMaskSize, scene.mask_flip_probability, mask_noise);
    write_npy(dir / "gt_mask" / (stem + "_object_mask.npy"), {kSynthMaskSize, kSynthMaskSize},
              noisy_mask.data());

    // The person: 2D vertices, reference-unit mesh and joints.
    std::vector<float> v2d;
    v2d.reserve(2 * person.vertices.size());
    for (const auto& p : person.vertices) {
      v2d.push_back(float(f * p[0] / p[2] + cx + noise_px * gaussian()));
      v2d.push_back(float(f * p[1] / p[2] + cy + noise_px * gaussian()));
    }
    write_npy(dir / "smplv2d" / (stem + ".npy"), {person.vertices.size(), 2}, v2d.data());
    const PersonFrame reference = to_reference_units(person, scene.height_cm);
    write_obj(dir / "smplmesh" / (stem + ".obj"), {reference.vertices, mannequin.triangles()});
    std::vector<float> joints;
    for (const auto& j : reference.joints) joints.insert(joints.end(), j.begin(), j.end());
    if (scene.detected.at(t))
      write_npy(dir / "joints3d" / (stem + ".npy"), {spin::kJointCount, 3}, joints.data());
    else  // the reader's "no human this frame": 147 values in one row (shape[0] == 147)
      write_npy(dir / "joints3d" / (stem + ".npy"), {joints.size()}, joints.data());

    // The frame: nearest face per pixel, flat colour per part, Lambert shading from the
    // face normal with the light at the camera.
    std::vector<float> all = object;
    for (const auto& p : person.vertices) all.insert(all.end(), p.begin(), p.end());
    for (const auto& p : table.vertices) all.insert(all.end(), p.begin(), p.end());
    const HardResult hard = frame_raster->render_hard({frame_item}, all);
    const auto& triangles = frame_scene->models[0].triangles;
    std::vector<uint8_t> rgb(std::size_t(kSynthWidth) * kSynthHeight * 3);
    for (std::size_t i = 0; i < std::size_t(kSynthWidth) * kSynthHeight; ++i) {
      const int32_t face = hard.face[i];
      Rgb c = background;
      if (face >= 0) {
        const auto& tri = triangles[std::size_t(face)];
        const float* a = &all[3 * tri[0]];
        const float* b = &all[3 * tri[1]];
        const float* d = &all[3 * tri[2]];
        const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        const double e2[3] = {d[0] - a[0], d[1] - a[1], d[2] - a[2]};
        const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                             e1[0] * e2[1] - e1[1] * e2[0]};
        const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) + 1e-30;
        const double shade = 0.35 + 0.65 * std::abs(n[2]) / len;
        const uint32_t ft = uint32_t(face);
        if (ft >= object_triangles + person_triangles)
          c = table_colour;
        else if (ft >= object_triangles)
          c = person_colour;
        else if (ft >= moving.triangle_begin && ft < moving.triangle_end)
          c = part_colour;
        else
          c = base_colour;
        c = {c.r * shade, c.g * shade, c.b * shade};
      }
      rgb[3 * i + 0] = uint8_t(std::clamp(std::lround(c.r), 0L, 255L));
      rgb[3 * i + 1] = uint8_t(std::clamp(std::lround(c.g), 0L, 255L));
      rgb[3 * i + 2] = uint8_t(std::clamp(std::lround(c.b), 0L, 255L));
    }
    write_jpeg_atomic(dir / "frames" / (stem + ".jpg"), kSynthWidth, kSynthHeight, rgb);
  }
}

}  // namespace

void write_synth_video(const fs::path& dir, const ArticulatedModel& model, const SynthScene& scene,
                       const Mannequin& mannequin, unsigned threads) {
  // Written whole into a temporary folder that then replaces dir: a shorter video written
  // over a longer one leaves none of its frames, and a failed write leaves the old video.
  make_dirs(dir.parent_path());
  write_folder_atomic(dir, [&](const fs::path& temp) {
    write_video_files(temp, model, scene, mannequin, threads);
  });
}

namespace {

// synth.json's object (synth_manifest_json).
nlohmann::json manifest_of(const SynthOptions& options) {
  const auto optional = [](const std::optional<uint32_t>& v) {
    return v ? nlohmann::json(*v) : nlohmann::json();
  };
  return {{"generator", "hoifit synth"},
          {"hoifit_version", kHoifitVersion},
          {"preset", options.preset == SynthPreset::Clean ? "clean" : "d3d"},
          {"seed", options.seed},
          {"frames", options.frames ? nlohmann::json(options.frames) : nlohmann::json()},
          {"model_index", optional(options.model_index)},
          {"part", optional(options.part)}};
}

}  // namespace

std::string synth_manifest_json(const SynthOptions& options) {
  return manifest_of(options).dump(2) + "\n";
}

namespace {

// Before anything is written: out may take this dataset (see write_synth_dataset).
void check_or_clear_dataset(const fs::path& out, const SynthOptions& options) {
  const fs::path manifest_path = out / "synth.json";
  const nlohmann::json wanted = manifest_of(options);
  std::error_code ec;
  if (!fs::exists(manifest_path, ec)) {
    // Without synth.json, videos or CAD models already there are someone else's (or an older
    // hoifit's): nothing is added to them, and --replace does not apply.
    bool holds_videos = false;
    if (fs::is_directory(out / "videos", ec)) {
      for (const fs::path& category : list_directories(out / "videos"))
        holds_videos = holds_videos || !list_directories(category).empty();
    }
    const bool holds_models =
        fs::is_directory(out / "cad", ec) && !list_directories(out / "cad").empty();
    if (holds_videos || holds_models) {
      throw bad_input((out / (holds_videos ? "videos" : "cad")).string() + ": holds " +
                      (holds_videos ? "videos" : "CAD models") +
                      " but there is no synth.json beside it (not a dataset of this hoifit "
                      "synth, or an older one's; --replace removes only a dataset with one): "
                      "use another --out or remove it");
    }
    return;
  }
  const nlohmann::json found =
      nlohmann::json::parse(read_file(manifest_path, 1 << 20), nullptr, false);
  if (!found.is_object() || !found.contains("generator") || found["generator"] != "hoifit synth") {
    throw bad_input(manifest_path.string() +
                    ": not a hoifit synth manifest (corrupt, or another tool's file): nothing "
                    "is written or removed; use another --out");
  }
  std::string difference;
  for (const auto& [key, value] : wanted.items()) {
    const auto it = found.find(key);
    if (it != found.end() && *it == value) continue;
    difference += std::string(difference.empty() ? "" : ", ") + key + " " +
                  (it == found.end() ? std::string("absent") : it->dump()) + ", now " +
                  value.dump();
  }
  if (difference.empty()) return;
  if (!options.replace) {
    throw bad_input(manifest_path.string() + ": the dataset there was made with other options (" +
                    difference +
                    "); its videos would mix with these: use another --out, or --replace to "
                    "remove its videos/ and cad/ first");
  }
  for (const char* folder : {"videos", "cad"}) {
    fs::remove_all(out / folder, ec);
    if (ec) throw bad_input((out / folder).string() + ": cannot remove (" + ec.message() + ")");
  }
}

}  // namespace

std::size_t write_synth_dataset(const fs::path& out, const SynthOptions& options) {
  const std::vector<std::string> categories =
      options.categories.empty() ? synth_categories() : options.categories;
  check_or_clear_dataset(out, options);
  make_dirs(out);
  write_file_atomic(out / "synth.json", synth_manifest_json(options));
  const Mannequin mannequin;
  std::size_t written = 0;
  auto check_stop = [&] {
    if (options.stop != nullptr && options.stop->load()) throw interrupted_error();
  };
  for (const std::string& category : categories) {
    const std::vector<ArticulatedModel> models = make_category_models(category);
    // The CAD models, under their numeric ids (3d_info.txt's CAD id is a number).
    for (uint32_t m = 0; m < models.size(); ++m) {
      check_stop();
      ArticulatedModel renamed = models[m];
      renamed.id = synth_cad_numeric_id(category, m);
      write_cad_model(out / "cad", renamed);
    }
    for (uint32_t v = 0; v < options.videos; ++v) {
      check_stop();
      const SynthScene scene = make_synth_scene(models, category, v, options);
      write_synth_video(out / "videos" / category / scene.video_name, models[scene.model_index],
                        scene, mannequin, options.threads);
      ++written;
    }
  }
  return written;
}

}  // namespace hoifit
