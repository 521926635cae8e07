// Synthetic scenes: drawing a scene and posing its object and person (synth.hpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>

#include "hoifit/error.hpp"
#include "hoifit/synth.hpp"
#include "hoifit/synth_cad.hpp"

namespace hoifit {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

// splitmix64: a tiny, fully specified generator (std:: distributions are not portable
// across standard libraries, and the same seed must give the same bytes).
class Random {
 public:
  explicit Random(uint64_t seed) : state_(seed) {}
  uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  uint32_t below(uint32_t n) { return uint32_t(uniform() * n); }  // [0, n)
  double normal() {  // Box-Muller
    const double u1 = 1.0 - uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }

 private:
  uint64_t state_;
};

uint64_t hash_string(std::string_view s) {  // FNV-1a
  uint64_t h = 0xcbf29ce484222325ull;
  for (const char c : s) h = (h ^ uint8_t(c)) * 0x100000001b3ull;
  return h;
}

// Rounds a value as the text files store it ("%.9f" / "%.6f"), so that the scene holds
// exactly what a reader gets back from 3d_info.txt and jointstate.txt.
double as_written(double value, int decimals) {
  char buffer[512];  // "%.9f" of any double fits (at most 309 digits before the point)
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return std::strtod(buffer, nullptr);
}

Mat3d multiply(const Mat3d& a, const Mat3d& b) {
  Mat3d m{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) m[i][j] += a[i][k] * b[k][j];
  return m;
}
Vec3d apply(const Mat3d& m, const Vec3d& v) {
  return {m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
          m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
          m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2]};
}
Vec3d apply_transposed(const Mat3d& m, const Vec3d& v) {
  return {m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
          m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
          m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2]};
}

// Real sizes (width x, height y, depth z; cm) and setting of each category.
struct CategorySetting {
  std::string_view name, prefix;
  Vec3d size_cm;
  double table_cm;          // height of the surface it stands on
  double min_depth, max_depth;  // distance of its centre from the camera, cm
};
constexpr std::array<CategorySetting, 9> kSettings = {{
    {"dishwasher", "b001", {60, 85, 60}, 0, 200, 300},
    {"laptop", "b003", {33, 2, 23}, 75, 170, 240},
    {"microwave", "b004", {50, 30, 38}, 90, 180, 260},
    {"refrigerator", "b005", {70, 180, 70}, 0, 230, 300},
    {"trashcan", "b006", {35, 65, 35}, 0, 200, 280},
    {"washingmachine", "b007", {60, 85, 60}, 0, 200, 300},
    {"oven", "b009", {60, 90, 60}, 0, 200, 300},
    {"storage_revolute", "b008", {80, 100, 45}, 0, 200, 300},
    {"storage_prismatic", "b108", {60, 90, 50}, 0, 200, 300},
}};

const CategorySetting& setting_of(std::string_view category) {
  for (const auto& s : kSettings)
    if (s.name == category) return s;
  throw bad_input("unknown synthetic category \"" + std::string(category) + "\"");
}

double smoothstep(double t) { return t * t * (3.0 - 2.0 * t); }

// The part motion per frame: still, opening, sometimes partly closing, still. Returns the
// first and last interaction frames through `first`/`last`.
std::vector<double> draw_schedule(Random& rng, uint32_t frames, double open_to,
                                  uint32_t& first, uint32_t& last) {
  const uint32_t n = frames;
  uint32_t still = std::max<uint32_t>(1, uint32_t(std::lround(n * rng.uniform(0.1, 0.2))));
  uint32_t open = std::max<uint32_t>(2, uint32_t(std::lround(n * rng.uniform(0.35, 0.45))));
  uint32_t close = 0;
  const bool closes = rng.uniform() < 0.4;
  const double close_to = open_to * rng.uniform(0.6, 0.85);
  if (closes && n >= 12) close = std::max<uint32_t>(2, uint32_t(std::lround(n * 0.15)));
  while (still + open + close + 1 > n && open > 1) --open;  // at least one still frame after
  std::vector<double> motion(n, 0.0);
  for (uint32_t i = 0; i < open; ++i) motion[still + i] = open_to * smoothstep(double(i + 1) / open);
  for (uint32_t i = 0; i < close; ++i)
    motion[still + open + i] =
        open_to + (close_to - open_to) * smoothstep(double(i + 1) / close);
  const double end = motion[still + open + close - 1];
  for (uint32_t t = still + open + close; t < n; ++t) motion[t] = end;
  // The hand is on the part from the last still frame (it grabs, then pulls) to the last
  // moving one: the frames t and t+1 of every change, the reference's interaction frames.
  first = still - 1;
  last = still + open + close - 1;
  return motion;
}

}  // namespace

std::string_view synth_video_prefix(std::string_view category) {
  return setting_of(category).prefix;
}

std::string synth_cad_numeric_id(std::string_view category, uint32_t model_index) {
  const auto& categories = synth_categories();
  const auto it = std::find(categories.begin(), categories.end(), category);
  if (it == categories.end())
    throw bad_input("unknown synthetic category \"" + std::string(category) + "\"");
  return std::to_string(1000 * (uint32_t(it - categories.begin()) + 1) + model_index + 1);
}

SynthScene make_synth_scene(const std::vector<ArticulatedModel>& models,
                            std::string_view category, uint32_t video_index,
                            const SynthOptions& options) {
  const CategorySetting& setting = setting_of(category);
  if (models.empty()) throw bad_input("no models for category \"" + std::string(category) + "\"");
  const bool noisy = options.preset == SynthPreset::D3d;
  Random rng(options.seed ^ hash_string(category) ^ (uint64_t(video_index + 1) * 0xD1B54A32D192ED03ull));

  SynthScene scene;
  scene.category = std::string(category);
  char number[16];
  std::snprintf(number, sizeof number, "%04u", video_index + 1);
  scene.video_name = std::string(setting.prefix) + "-" + number;

  // Model, part, hand, contact vertex.
  scene.model_index = rng.below(uint32_t(models.size()));
  const ArticulatedModel& model = models[scene.model_index];
  if (model.movable_count() == 0) throw bad_input("model " + model.id + " has no movable part");
  scene.part = rng.below(uint32_t(model.movable_count()));
  scene.hand = rng.uniform() < 0.5 ? Hand::Left : Hand::Right;
  const auto& contacts = model.parts[scene.part].contacts;
  if (contacts.empty()) throw bad_input("model " + model.id + " part has no contact vertex");
  scene.contact_vertex = contacts[rng.below(uint32_t(contacts.size()))];

  // Camera and object placement.
  scene.focal = as_written(rng.uniform(1000, 1500), 9);
  // Positive pitch turns the object's top towards the camera (seen from slightly above).
  scene.pitch = as_written(rng.uniform(0.05, 0.25), 9);
  scene.yaw = as_written(rng.uniform(-60, 60) * kDeg, 9);
  scene.roll = as_written(rng.uniform(-0.05, 0.05), 9);
  const double depth = rng.uniform(setting.min_depth, setting.max_depth);
  scene.table_cm = setting.table_cm;
  const Aabb box = bounding_box(model);
  Vec3d s{};
  for (int a = 0; a < 3; ++a) {
    scene.dimensions_cm[a] = as_written(setting.size_cm[a] * rng.uniform(0.9, 1.1), 9);
    s[a] = scene.dimensions_cm[a] / double(box.max[a] - box.min[a]);
  }
  // The camera aims roughly at the object: its centre projects near the image centre.
  Vec3d x{rng.uniform(-0.15, 0.15) * depth, rng.uniform(-0.05, 0.1) * depth, depth};
  for (auto& c : x) c = 100.0 * as_written(c / 100.0, 9);  // metres in 3d_info.txt
  const Mat3d rotation = multiply(
      multiply(rotation_about_axis({1, 0, 0}, scene.pitch), rotation_about_axis({0, 1, 0}, scene.yaw)),
      rotation_about_axis({0, 0, 1}, scene.roll));
  scene.pose.r6 = rotation_6d_from_matrix(rotation);
  scene.pose.x = x;
  scene.pose.s = s;
  scene.pose.theta.assign(model.movable_count(), 0.0);

  // Part motion: revolute in degrees as written, prismatic in cm.
  const Joint& joint = model.joints[scene.part];
  const uint32_t frames = options.frames ? options.frames : 20 + rng.below(21);
  double open_to = 0;
  if (joint.type == JointType::Revolute) {
    const double upper_deg = joint.upper / kDeg;
    open_to = std::min(rng.uniform(40, 100), std::max(0.0, upper_deg - 1.0));
  } else {
    // The limit is in model units; in cm it is scaled by s along the axis.
    const Vec3d a = cad_to_camera(joint.axis);
    const double scale = std::sqrt(std::pow(s[0] * a[0], 2) + std::pow(s[1] * a[1], 2) +
                                   std::pow(s[2] * a[2], 2));
    open_to = std::min(rng.uniform(20, 40), 0.95 * joint.upper * scale);
  }
  uint32_t first = 0, last = 0;
  const std::vector<double> unit = draw_schedule(rng, frames, 1.0, first, last);
  scene.interacting.assign(frames, false);
  for (uint32_t t = first; t <= last; ++t) scene.interacting[t] = true;
  auto set_motion = [&](double amplitude) {
    scene.motion.resize(frames);
    for (uint32_t t = 0; t < frames; ++t) {
      const double written = as_written(amplitude * unit[t], 6);
      scene.motion[t] = joint.type == JointType::Revolute ? written * kDeg : written;
    }
  };

  // The person.
  scene.height_cm = noisy ? rng.uniform(155, 190) : 175.0;
  scene.detected.assign(frames, true);
  if (noisy) {
    const double r = rng.uniform(3, 8);
    Vec3d d{rng.normal(), rng.normal(), rng.normal()};
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) + 1e-12;
    for (int a = 0; a < 3; ++a) scene.palm_offset_cm[a] = r * d[a] / n;
    scene.facing_jitter = rng.normal() * 10.0 * kDeg;
    scene.vertex_noise_px = 3.0;
    scene.mask_flip_probability = 0.3;
    if (rng.uniform() < 0.5) scene.detected[rng.below(frames)] = false;
  }

  // A part that moves out of the person's reach (a bottom-hinged door opening towards the
  // floor) opens less: the amplitude shrinks by 10 % steps until the palm reaches the
  // contact vertex (without the d3d offset and jitter) on every interaction frame.
  {
    const Mannequin mannequin;
    SynthScene probe = scene;
    probe.palm_offset_cm = {0, 0, 0};
    probe.facing_jitter = 0;
    auto reaches = [&](double amplitude) {
      for (uint32_t t = first; t <= last; ++t) {
        probe.motion.assign(frames, 0.0);
        const double value = amplitude * unit[t];
        probe.motion[t] = joint.type == JointType::Revolute ? value * kDeg : value;
        const PersonFrame person = mannequin.pose(synth_person_pose(model, probe, t));
        const auto& palm = person.vertices[mannequin.palm_vertex(scene.hand)];
        const Vec3d c = pose_vertex(model, synth_object_pose(model, probe, t), scene.contact_vertex);
        const double d = std::hypot(palm[0] - c[0], palm[1] - c[1], palm[2] - c[2]);
        if (d > 0.5) return false;
      }
      return true;
    };
    for (int step = 0; step < 20 && !reaches(open_to); ++step) open_to *= 0.9;
  }
  set_motion(open_to);
  scene.noise_seed = rng.next();
  return scene;
}

ObjectPose synth_object_pose(const ArticulatedModel& model, const SynthScene& scene,
                             std::size_t frame) {
  ObjectPose pose = scene.pose;
  pose.theta.assign(model.movable_count(), 0.0);
  pose.theta[scene.part] = scene.motion.at(frame);
  return pose;
}

PersonPose synth_person_pose(const ArticulatedModel& model, const SynthScene& scene,
                             std::size_t frame) {
  // The person follows the contact vertex: during the interaction, the frame's; before it,
  // the first interaction frame's; after it, the last one's (feet placed for that frame).
  std::size_t anchor = frame;
  const auto first = std::find(scene.interacting.begin(), scene.interacting.end(), true);
  const auto last = std::find(scene.interacting.rbegin(), scene.interacting.rend(), true);
  if (first != scene.interacting.end() && !scene.interacting.at(frame)) {
    const std::size_t f = std::size_t(first - scene.interacting.begin());
    const std::size_t l = scene.interacting.size() - 1 - std::size_t(last - scene.interacting.rbegin());
    anchor = frame < f ? f : l;
  }
  Vec3d target = pose_vertex(model, synth_object_pose(model, scene, anchor), scene.contact_vertex);
  for (int a = 0; a < 3; ++a) target[a] += scene.palm_offset_cm[a];

  // Place the person in the object's level frame (camera axes turned by R^-1 about x), where
  // the floor is y = const and the object's front faces -z: the person faces +z (yaw 0).
  const Mat3d rotation = rotation_from_6d(scene.pose.r6);
  Vec3d local = target;
  for (int a = 0; a < 3; ++a) local[a] -= scene.pose.x[a];
  local = apply_transposed(rotation, local);
  const Aabb box = bounding_box(model);
  const double floor_y = -double(box.min[1]) * scene.pose.s[1] + scene.table_cm;
  const double yaw_local = scene.facing_jitter;
  const Vec3d feet_local =
      Mannequin::stance_for_reach(local, floor_y, yaw_local, scene.hand, scene.height_cm);

  PersonPose person;
  person.height_cm = scene.height_cm;
  person.hand = scene.hand;
  const Vec3d feet = apply(rotation, feet_local);
  for (int a = 0; a < 3; ++a) person.floor_position_cm[a] = feet[a] + scene.pose.x[a];
  const Vec3d heading = apply(rotation, {std::sin(yaw_local), 0.0, std::cos(yaw_local)});
  person.yaw = std::atan2(heading[0], heading[2]);
  person.up = apply(rotation, {0.0, -1.0, 0.0});
  if (scene.interacting.at(frame)) person.palm_target_cm = target;
  return person;
}

}  // namespace hoifit
