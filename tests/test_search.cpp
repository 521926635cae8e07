// The combination search (search.hpp) on synthetic videos: the conventions of the synthetic
// data and of the energy agree (the true pose has a near-zero mask energy), the window is
// inferred, failures are contained, and fits recover the truth.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <map>
#include <set>

#include "hoifit/cad.hpp"
#include "hoifit/energy.hpp"
#include "hoifit/search.hpp"
#include "hoifit/synth.hpp"
#include "hoifit/synth_cad.hpp"
#include "hoifit/eval.hpp"
#include "hoifit/result.hpp"
#include "hoifit/synth_cad.hpp"
#include "hoifit/video.hpp"
#include "raster_test_util.hpp"
#include "test_util.hpp"
#include "vulkan/context.hpp"

namespace hoifit {
namespace {

using TempDir = test::TaggedTempDir<"hoifit_search">;
using P = ParamLayout;

struct SynthVideo {
  TempDir dir;
  Video video;
  std::vector<std::shared_ptr<const ArticulatedModel>> models;
  std::shared_ptr<const ArticulatedModel> truth;
  SynthScene scene;

  SynthVideo(const std::string& category, SynthPreset preset, uint32_t frames, uint64_t seed = 1) {
    SynthOptions options;
    options.preset = preset;
    options.categories = {category};
    options.videos = 1;
    options.frames = frames;
    options.seed = seed;
    write_synth_dataset(dir.path(), options);
    scene = make_synth_scene(make_category_models(category), category, 0, options);
    const auto videos = list_directories(dir.path() / "videos" / category);
    video = load_video(videos.at(0));
    for (ArticulatedModel& m : read_cad_models(dir.path() / "cad", category)) {
      models.push_back(std::make_shared<const ArticulatedModel>(std::move(m)));
      if (models.back()->id == video.annotation->cad_model_id) truth = models.back();
    }
  }
  static std::vector<std::filesystem::path> list_directories(const std::filesystem::path& dir) {
    std::vector<std::filesystem::path> out;
    for (const auto& e : std::filesystem::directory_iterator(dir)) out.push_back(e.path());
    std::sort(out.begin(), out.end());
    return out;
  }
};

// The true parameters of a synthetic video for combination `combo`.
std::vector<double> true_params(const Video& video, const ArticulatedModel& model,
                                const Combination& combo) {
  const ObjectAnnotation& a = *video.annotation;
  std::vector<double> p(P::size(video.frame_count()), 0.0);
  const auto r6 = rotation_6d_from_matrix(rotation_from_euler_xyz(a.pitch, a.yaw, a.roll));
  for (int j = 0; j < 6; ++j) p[P::kR6 + j] = r6[j];
  p[P::kContactR6 + 0] = p[P::kContactR6 + 4] = 1.0;
  const Aabb box = bounding_box(model);
  for (int k = 0; k < 3; ++k) {
    p[P::kX + k] = a.translation_m[k];
    p[P::kScale + k] = a.dimensions_cm[k] / double(box.max[k] - box.min[k]) / combo.ratio[k];
  }
  const bool prismatic = model.joints[combo.part].type == JointType::Prismatic;
  for (std::size_t t = 0; t < video.frame_count(); ++t) {
    const double m = (*video.part_motion)[t];
    p[P::kMotion + t] = prismatic ? m / 100.0 : m * 3.14159265358979323846 / 180.0;
  }
  return p;
}

// The mask term at the true pose of clean videos, at the reference's blur (sigma 1e-4 NDC^2)
// and at the annealed final blur (SearchOptions::sigma_final_px2 = 0.05 px^2). With ~2500
// triangles many faces lie within the blur radius of the contour, and 1 - prod(1 - D) over
// them makes the soft silhouette ~2 px wider than the hard mask at 256 px: the mask term's
// minimum over the object's scale is then well below 1 at sigma 1e-4, and close to 1 at the
// final blur, where the true pose also clearly beats one 3 cm to the side.
TEST(SearchConventions, TruePoseMinimisesTheMaskTermAtTheFinalBlur) {
  for (const char* category : {"refrigerator", "storage_prismatic", "laptop"}) {
    SCOPED_TRACE(category);
    SynthVideo s(category, SynthPreset::Clean, 4);
    ASSERT_TRUE(s.truth);
    const auto focal = *s.video.focal();
    FitProblem problem = make_video_problem(s.video, focal[0], focal[1], {1, 2}, Weights{}, 10);
    ASSERT_EQ(problem.mask_size, 256u);
    Combination combo;
    combo.part = s.video.annotation->part_id;
    combo.contact_vertex = s.truth->parts[combo.part].contacts.at(0);
    combo.ratio = {50, 50, 50};
    const std::vector<double> truth = true_params(s.video, *s.truth, combo);
    // Scaled by 0.94 ... 1.03 about the object's centre, and 3 cm to the side.
    std::vector<std::vector<double>> params;
    std::vector<double> scales;
    for (int k = -6; k <= 3; ++k) {
      scales.push_back(1.0 + 0.01 * k);
      params.push_back(truth);
      for (int i = 0; i < 3; ++i) params.back()[P::kScale + i] *= scales.back();
    }
    params.push_back(truth);
    params.back()[P::kX + 0] += 0.03;
    std::vector<const std::vector<double>*> pointers;
    for (const auto& p : params) pointers.push_back(&p);
    const std::vector<Combination> combos(params.size(), combo);
    auto rasterizer = make_cpu_rasterizer(2);
    auto best_scale = [&](double sigma, double* at_truth, double* off) {
      problem.sigma = problem.sigma_final = sigma;
      BatchEnergy energy(problem, {s.truth}, *rasterizer, 2);
      const auto e = energy.evaluate(combos, pointers, 0, false);
      std::size_t best = 0;
      for (std::size_t i = 0; i < scales.size(); ++i) {
        if (e[i].terms.mask < e[best].terms.mask) best = i;
      }
      *at_truth = e[6].terms.mask;
      *off = e.back().terms.mask;
      return scales[best];
    };
    double truth_e = 0, off_e = 0;
    const double reference = best_scale(1e-4, &truth_e, &off_e);
    EXPECT_LE(reference, 0.98) << "the bias that annealing removes";
    const double final_sigma = 0.05 / (128.0 * 128.0);
    const double annealed = best_scale(final_sigma, &truth_e, &off_e);
    EXPECT_GE(annealed, 0.99);
    EXPECT_LE(annealed, 1.01);
    EXPECT_LT(truth_e, 0.5 * off_e) << "true " << truth_e << " vs 3 cm off " << off_e;
  }
}

TEST(SearchConventions, MaskBlurAnnealsGeometrically) {
  FitProblem p;
  p.sigma = 1e-4;
  p.sigma_final = 1e-6;
  p.anneal_begin = 100;
  p.anneal_end = 150;
  EXPECT_EQ(p.mask_sigma(0), 1e-4);
  EXPECT_EQ(p.mask_sigma(100), 1e-4);
  EXPECT_NEAR(p.mask_sigma(125), 1e-5, 1e-12);
  EXPECT_EQ(p.mask_sigma(150), 1e-6);
  EXPECT_EQ(p.mask_sigma(200), 1e-6);
  p.sigma_final = p.sigma;  // no annealing
  EXPECT_EQ(p.mask_sigma(125), 1e-4);
}

// Errors of a result against the synthetic truth: orientation (deg), location (cm), motion
// (deg or cm), dimensions (cm).
struct Errors {
  double orientation, location, motion, dimension;
};
Errors errors_of(const FitResult& r, const Video& video) {
  const ObjectAnnotation& a = *video.annotation;
  const Mat3d gt = rotation_from_euler_xyz(a.pitch, a.yaw, a.roll);
  double trace = 0;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) trace += r.rotation[i][k] * gt[i][k];
  Errors e;
  e.orientation = std::acos(std::clamp((trace - 1) / 2, -1.0, 1.0)) * 180.0 / 3.14159265358979;
  double d2 = 0, dim = 0, motion = 0;
  for (int k = 0; k < 3; ++k) {
    d2 += std::pow(r.translation_cm[k] - 100.0 * a.translation_m[k], 2);
    dim += std::abs(r.dimensions_cm[k] - a.dimensions_cm[k]) / 3.0;
  }
  for (std::size_t t = 0; t < video.frame_count(); ++t) {
    motion += std::abs(r.part_motion[t] - (*video.part_motion)[t]) / double(video.frame_count());
  }
  e.location = std::sqrt(d2);
  e.motion = motion;
  e.dimension = dim;
  return e;
}

SearchOptions quick_options(uint32_t mask_size, uint32_t iterations) {
  SearchOptions o;
  o.mask_size = mask_size;
  o.iterations = iterations;
  o.threads = 2;
  return o;
}

// The accuracy bar on clean videos with the true model, part and hand given. Kept
// fast: 12 frames and 128x128 masks instead of 20-40 frames and 256x256 (at 64x64 the
// fridge, ~30 px tall, missed 5 cm by the quantisation of its silhouette: 6.2 cm; the
// full-size runs are scripts/bench-accuracy.sh's job). Measured: fridge 0.55 deg, 3.78 cm,
// 1.14 deg, 1.84 cm (inferred window 2-8, the truth's 1-8); chest 1.46 deg, 4.85 cm, 0.88 cm,
// 1.09 cm (window 1-6, exact); with the start's motion 0 (before follow_palm) 0.54, 3.21,
// 1.15, 1.49 and 1.85, 2.85, 0.73, 0.87: the chest's location is now near the bar (4.85
// against 5 cm). The window rule before (mask change next to a palm) found the
// fridge's 1-8 (0.87 cm) and the chest's 2-5 (4.90 cm: 3 m away, seen at 45 deg, the chest
// was fitted 1.5 % too large and as much too far).
TEST(SearchFit, CleanVideoWithTheTrueModelIsRecovered) {
  for (const char* category : {"refrigerator", "storage_prismatic"}) {
    SCOPED_TRACE(category);
    SynthVideo s(category, SynthPreset::Clean, 12, 3);
    SearchOptions o = quick_options(128, 200);
    o.model_id = s.truth->id;
    o.part = s.scene.part;
    o.hand = s.scene.hand;
    auto rasterizer = make_cpu_rasterizer(2);
    const FitResult r = fit_video(s.video, s.models, *rasterizer, o);
    const Errors e = errors_of(r, s.video);
    EXPECT_LT(e.orientation, 5.0);
    auto list = [](const std::vector<uint32_t>& v) {
      std::string out;
      for (uint32_t t : v) out += std::to_string(t) + " ";
      return out;
    };
    std::printf("[ info ] %s: orientation %.2f deg, location %.2f cm, motion %.2f, dimension %.2f "
                "cm; window %s(truth %s)\n",
                category, e.orientation, e.location, e.motion, e.dimension,
                list(r.interaction_frames).c_str(), r.gt_window ? list(*r.gt_window).c_str() : "-");
    // The bars. Before the blur annealing and the aspect prior (issue 5's note) the
    // fridge sat on a flat scale-depth valley, biased by the soft silhouette's bloat, at
    // 6-9 cm, and the chest's depth came out 20-30 cm short.
    EXPECT_LT(e.location, 5.0);
    EXPECT_LT(e.motion, std::string(category) == "storage_prismatic" ? 2.0 : 5.0);
    EXPECT_LT(e.dimension, 5.0);
    EXPECT_EQ(r.window_source, "auto");
    ASSERT_TRUE(r.gt_window);
    // The inferred window is the truth's up to one frame, two for the drawer: its first and
    // last steps (2.7 cm here, eased in and out) move its silhouette by less than a pixel.
    std::size_t differ = 0;
    for (uint32_t t = 0; t < 12; ++t) {
      const bool a = std::count(r.interaction_frames.begin(), r.interaction_frames.end(), t) > 0;
      const bool b = std::count(r.gt_window->begin(), r.gt_window->end(), t) > 0;
      differ += a != b;
    }
    EXPECT_LE(differ, std::string(category) == "storage_prismatic" ? 2u : 1u)
        << "inferred " << list(r.interaction_frames) << ", truth " << list(*r.gt_window);
  }
}

// The model choice: on a clean video per category (8 frames, 128 px masks, the hand
// given to halve the combinations; every model, part and contact vertex searched), the
// chosen model is the true one, by a margin: the true model's lowest mask term (what
// chooses the model, SearchOptions::selection) is below 0.9x every other model's lowest.
// The scene draws its object at 0.9-1.1x its model's designed size per axis
// (synth_model_size_cm), so proportions and part layout tell the models apart.
TEST(SearchFit, SearchOverAllModelsPicksTheTrueOne) {
  for (const char* category : {"refrigerator", "microwave", "storage_prismatic", "laptop"}) {
    SCOPED_TRACE(category);
    SynthVideo s(category, SynthPreset::Clean, 8, 3);
    SearchOptions o = quick_options(128, 200);
    o.hand = s.scene.hand;
    auto rasterizer = make_cpu_rasterizer(2);
    const FitResult r = fit_video(s.video, s.models, *rasterizer, o);
    std::map<std::string, double> best, best_selection;  // per model: lowest mask, selection
    for (const CombinationResult& c : r.combinations) {
      if (c.failed || !c.selection_energy) continue;
      auto [it, fresh] = best.emplace(c.cad_id, c.terms.at("mask"));
      if (!fresh) it->second = std::min(it->second, c.terms.at("mask"));
      auto [jt, fresh2] = best_selection.emplace(c.cad_id, *c.selection_energy);
      if (!fresh2) jt->second = std::min(jt->second, *c.selection_energy);
    }
    ASSERT_EQ(best.size(), s.models.size());
    std::string line;
    for (const auto& [id, e] : best)
      line += " " + id + ": mask " + std::to_string(e) + " selection " +
              std::to_string(best_selection.at(id));
    std::printf("[ info ] %s: truth %s, chosen %s;%s\n", category, s.truth->id.c_str(),
                r.cad_id.c_str(), line.c_str());
    EXPECT_EQ(r.cad_id, s.truth->id);
    EXPECT_EQ(r.part, s.scene.part);
    for (const auto& [id, e] : best) {
      if (id != s.truth->id) {
        EXPECT_LT(best.at(s.truth->id), 0.9 * e) << id;
      }
    }
  }
}

// The ranking modes on one short fit of every model: model-by-mask orders the models by the
// lowest mask term of their combinations and, within a model, by the selection energy
// without the size term; no-size and reference order all combinations by that energy
// (reference with the size term). The fits are the same whatever the mode.
TEST(SearchSelection, RankingModes) {
  SynthVideo s("microwave", SynthPreset::Clean, 4, 5);
  SearchOptions o = quick_options(32, 4);
  o.hand = s.scene.hand;
  auto cpu = make_cpu_rasterizer(2);
  std::map<SelectionMode, FitResult> results;
  for (SelectionMode mode :
       {SelectionMode::ModelByMask, SelectionMode::NoSize, SelectionMode::Reference}) {
    o.selection = mode;
    results.emplace(mode, fit_video(s.video, s.models, *cpu, o));
  }
  const auto selection = [](const CombinationResult& c, bool with_size) {
    double e = 0;
    for (const auto& [name, value] : c.terms) {
      const double w = name == "contact" || name == "facing" ? 0.3 : 1.0;
      if (name != "center" && name != "aspect" && (with_size || name != "size")) e += w * value;
    }
    return e;
  };
  for (auto& [mode, r] : results) {
    SCOPED_TRACE(int(mode));
    ASSERT_GT(r.combinations.size(), 2u);
    EXPECT_EQ(nlohmann::json::parse(r.settings_json).at("selection"),
              mode == SelectionMode::ModelByMask ? "model-by-mask"
              : mode == SelectionMode::NoSize    ? "no-size"
                                                 : "reference");
    std::map<std::string, double> lowest_mask;
    for (const CombinationResult& c : r.combinations) {
      auto [it, fresh] = lowest_mask.emplace(c.cad_id, c.terms.at("mask"));
      if (!fresh) it->second = std::min(it->second, c.terms.at("mask"));
    }
    ASSERT_GT(lowest_mask.size(), 1u);
    for (std::size_t i = 0; i + 1 < r.combinations.size(); ++i) {
      const CombinationResult& a = r.combinations[i];
      const CombinationResult& b = r.combinations[i + 1];
      const bool with_size = mode == SelectionMode::Reference;
      EXPECT_NEAR(*a.selection_energy, selection(a, with_size), 1e-12 + 1e-9 * *a.selection_energy);
      if (mode == SelectionMode::ModelByMask && a.cad_id != b.cad_id) {
        EXPECT_LT(lowest_mask.at(a.cad_id), lowest_mask.at(b.cad_id)) << i;
      } else {
        EXPECT_LE(*a.selection_energy, *b.selection_energy) << i;
      }
    }
    // model-by-mask: each model's combinations are together, the models by lowest mask.
    if (mode == SelectionMode::ModelByMask) {
      std::set<std::string> done;
      for (std::size_t i = 0; i < r.combinations.size(); ++i) {
        const std::string& id = r.combinations[i].cad_id;
        if (i > 0 && r.combinations[i - 1].cad_id != id) {
          EXPECT_TRUE(done.insert(r.combinations[i - 1].cad_id).second);
        }
        EXPECT_FALSE(done.count(id)) << id;
      }
      auto best =
          std::min_element(lowest_mask.begin(), lowest_mask.end(),
                           [](const auto& x, const auto& y) { return x.second < y.second; });
      EXPECT_EQ(r.cad_id, best->first);
    }
    // The same fits: each combination's terms are the same in every mode.
    EXPECT_EQ(r.combinations.size(), results.begin()->second.combinations.size());
  }
}

// --init gt starts the true model and part at the ground truth: with a vanishing learning
// rate the result is the truth (through raw_motion and back with --motion steps too); a
// model that is not the truth's starts as auto.
TEST(SearchInit, GtStartsTheTrueCombinationAtTheTruth) {
  SynthVideo s("refrigerator", SynthPreset::Clean, 6, 2);
  const ObjectAnnotation& a = *s.video.annotation;
  for (bool steps : {false, true}) {
    SCOPED_TRACE(steps ? "motion steps" : "free motion");
    SearchOptions o = quick_options(32, 1);
    o.init = InitMode::Truth;
    o.lr = 1e-9;
    o.model_id = s.truth->id;
    o.part = a.part_id;
    o.motion_steps = steps;
    auto rasterizer = make_cpu_rasterizer(2);
    const FitResult r = fit_video(s.video, s.models, *rasterizer, o);
    ASSERT_FALSE(r.interaction_frames.empty());
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(r.translation_cm[k], 100.0 * a.translation_m[k], 1e-5);
      EXPECT_NEAR(r.dimensions_cm[k], a.dimensions_cm[k], 1e-5);
    }
    const std::array<double, 3> euler{a.pitch, a.yaw, a.roll};
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.euler_xyz_rad[k], euler[k], 1e-6);
    ASSERT_EQ(r.part_motion.size(), s.video.part_motion->size());
    for (std::size_t t = 0; t < r.part_motion.size(); ++t) {
      EXPECT_NEAR(r.part_motion[t], (*s.video.part_motion)[t], 1e-5) << t;
    }
  }
  SearchOptions o = quick_options(32, 1);
  o.init = InitMode::Truth;
  for (const auto& m : s.models) {
    if (m->id != s.truth->id) o.model_id = m->id;
  }
  auto rasterizer = make_cpu_rasterizer(2);
  EXPECT_TRUE(test::throws_bad_input_with(
      [&] { fit_video(s.video, s.models, *rasterizer, o); },
      {s.video.dir.string(), "--init gt", a.cad_model_id, "not among the combinations"}))
      << "no true combination";
}

// --init auto starts the part's motion where the palm takes it (search.cpp, follow_palm):
// before any step (lr ~0, one iteration) the start's motion, over the inferred window and
// after it, is close to the truth on a clean video with a door and one with a drawer; the
// reference's start (motion 0) is off by the whole opening. Measured: the drawer's start is
// the truth's (0.00 cm off); the door's is 0.35x its opening off (19.7 deg against 55.7),
// since the window's first frame, taken as closed, is already 10 deg open, and the start's
// scale (from the masks' box) makes the door's radius ~1.2x too long.
TEST(SearchInit, AutoStartsThePartFollowingThePalm) {
  for (const char* category : {"refrigerator", "storage_prismatic"}) {
    SCOPED_TRACE(category);
    SynthVideo s(category, SynthPreset::Clean, 12, 3);
    SearchOptions o = quick_options(32, 1);
    o.lr = 1e-9;
    o.model_id = s.truth->id;
    o.part = s.scene.part;
    o.hand = s.scene.hand;
    auto rasterizer = make_cpu_rasterizer(2);
    const FitResult r = fit_video(s.video, s.models, *rasterizer, o);
    ASSERT_FALSE(r.interaction_frames.empty());
    const std::vector<double>& truth = *s.video.part_motion;
    ASSERT_EQ(r.part_motion.size(), truth.size());
    double error = 0, opening = 0;
    const uint32_t first = r.interaction_frames.front();
    for (uint32_t t = first; t < truth.size(); ++t) {
      error += std::abs(r.part_motion[t] - truth[t]);
      opening += std::abs(truth[t] - truth[first]);
    }
    const double n = double(truth.size() - first);
    std::printf(
        "[ info ] %s: start's motion %.2f off the truth from frame %u on (the truth "
        "opens %.2f on average there)\n",
        category, error / n, first, opening / n);
    EXPECT_GT(opening / n, 10.0);
    EXPECT_LT(error, 0.5 * opening);
  }
}

// The motion rescan (SearchOptions::rescan_at; search.cpp, rescan_motion) moves the frames
// the hand does not hold to where their masks put the part: the true combination starts at
// the truth (--init gt) except that its part is closed after the interaction window, with
// lr ~0 and the rescan at the second of two iterations. After it those frames lie within
// half a level's spacing (the joint's range / 6) of the truth; the frames up to the window's
// first are held as they were; with the rescan off they stay closed.
TEST(SearchRescan, FramesAfterTheWindowMoveToWhereTheirMasksPutThePart) {
  for (const char* category : {"refrigerator", "storage_prismatic"}) {
    SCOPED_TRACE(category);
    SynthVideo s(category, SynthPreset::Clean, 12, 3);
    const std::vector<double> truth = *s.video.part_motion;
    SearchOptions o = quick_options(64, 2);
    o.init = InitMode::Truth;
    o.lr = 1e-9;
    o.model_id = s.truth->id;
    o.part = s.video.annotation->part_id;
    o.hand = s.scene.hand;
    o.rescan_at = 0.5;
    auto rasterizer = make_cpu_rasterizer(2);
    const std::vector<uint32_t> window =
        fit_video(s.video, s.models, *rasterizer, o).interaction_frames;
    ASSERT_FALSE(window.empty());
    const uint32_t first = window.front(), last = window.back();
    ASSERT_LT(last + 3, truth.size()) << "needs frames after the window";
    for (std::size_t t = last + 1; t < truth.size(); ++t) (*s.video.part_motion)[t] = 0.0;
    const Joint& joint = s.truth->joints.at(*o.part);
    const bool prismatic = joint.type == JointType::Prismatic;
    const double unit = prismatic ? 100.0 : 180.0 / 3.14159265358979;  // stored -> deg or cm
    const double spacing = (joint.upper - joint.lower) * unit / 6.0;
    const FitResult on = fit_video(s.video, s.models, *rasterizer, o);
    o.rescan_at = 0;
    const FitResult off = fit_video(s.video, s.models, *rasterizer, o);
    ASSERT_EQ(on.interaction_frames, window);
    EXPECT_TRUE(on.combinations.front().rescanned);  // and result.json says so
    EXPECT_FALSE(off.combinations.front().rescanned);
    for (uint32_t t = 0; t <= first; ++t) EXPECT_NEAR(on.part_motion[t], truth[t], 1e-4) << t;
    for (std::size_t t = last + 1; t < truth.size(); ++t) {
      std::printf("[ info ] %s frame %zu: truth %.2f, rescan %.2f, without %.2f\n", category, t,
                  truth[t], on.part_motion[t], off.part_motion[t]);
      EXPECT_GT(std::abs(truth[t]), spacing) << t;
      EXPECT_NEAR(on.part_motion[t], truth[t], 0.5 * spacing + 1e-6) << t;
      EXPECT_NEAR(off.part_motion[t], 0.0, 1e-4) << t;
    }
  }
}

TEST(SearchFailures, NonFiniteCombinationIsStoppedAndTheOthersGoOn) {
  SynthVideo s("refrigerator", SynthPreset::Clean, 4, 2);
  SearchOptions o = quick_options(32, 6);
  o.model_id = s.truth->id;
  o.part = s.scene.part;
  o.inject_failure = 0;
  o.inject_failure_iteration = 3;
  auto rasterizer = make_cpu_rasterizer(2);
  const FitResult r = fit_video(s.video, s.models, *rasterizer, o);
  ASSERT_GE(r.combinations.size(), 2u);
  std::size_t failed = 0;
  for (const CombinationResult& c : r.combinations) {
    if (!c.failed) {
      EXPECT_TRUE(c.selection_energy && std::isfinite(*c.selection_energy));
      continue;
    }
    ++failed;
    EXPECT_NE(c.failure.find("iteration 3"), std::string::npos) << c.failure;
  }
  EXPECT_EQ(failed, 1u);
  EXPECT_FALSE(r.combinations.front().failed);  // the failed one is ranked last
  EXPECT_TRUE(r.combinations.back().failed);
}

TEST(SearchRobustness, FramesWithoutAPersonAndAnEmptyMaskStillFit) {
  SynthVideo s("storage_revolute", SynthPreset::D3d, 6, 5);
  s.video.humans[0].reset();
  s.video.humans[3].reset();
  std::fill(s.video.masks[5].begin(), s.video.masks[5].end(), 0.0f);
  SearchOptions o = quick_options(32, 20);
  o.model_id = s.truth->id;
  o.part = s.scene.part;
  o.hand = s.scene.hand;
  auto rasterizer = make_cpu_rasterizer(2);
  const FitResult r = fit_video(s.video, s.models, *rasterizer, o);
  EXPECT_FALSE(r.human_translation_cm[0]);
  EXPECT_TRUE(r.human_translation_cm[1]);
  EXPECT_TRUE(std::isfinite(r.energy));
  for (double m : r.part_motion) EXPECT_TRUE(std::isfinite(m));
}

TEST(SearchBackends, CpuAndVulkanGiveTheSameWinnerAndCloseParameters) {
  const std::unique_ptr<Rasterizer> vulkan = test::vulkan_rasterizer();  // none: fails
  SynthVideo s("microwave", SynthPreset::Clean, 4, 4);
  SearchOptions o = quick_options(64, 30);
  o.model_id = s.truth->id;
  o.sigma_final_px2 = 0;
  auto cpu = make_cpu_rasterizer(2);
  const FitResult a = fit_video(s.video, s.models, *cpu, o);
  const FitResult b = fit_video(s.video, s.models, *vulkan, o);
  EXPECT_EQ(a.cad_id, b.cad_id);
  EXPECT_EQ(a.part, b.part);
  EXPECT_EQ(a.hand, b.hand);
  EXPECT_EQ(a.contact_vertex, b.contact_vertex);
  // One evaluation at the same parameters agrees tightly: energies 1e-4 relative, gradients
  // 1e-3 relative L2 (float renderers summing in different orders).
  {
    const auto focal = *s.video.focal();
    Video reduced = s.video;
    reduced.masks = reduce_masks(s.video.masks, 256, 32);
    reduced.mask_size = 32;
    FitProblem problem = make_video_problem(reduced, focal[0], focal[1],
                                            a.interaction_frames, Weights{}, 30);
    Combination combo;
    combo.part = s.video.annotation->part_id;
    combo.contact_vertex = s.truth->parts[combo.part].contacts.at(0);
    combo.ratio = {50, 50, 50};
    const std::vector<double> p = true_params(s.video, *s.truth, combo);
    // At the reference's blur and sharper (the annealed blur of 256 px masks, 3e-6).
    for (double sigma : {1e-4, 1e-5, 0.05 / (128.0 * 128.0)}) {
      SCOPED_TRACE(sigma);
      problem.sigma = problem.sigma_final = sigma;
      BatchEnergy ec(problem, {s.truth}, *cpu, 2);
      const auto x = ec.evaluate({combo}, {&p}, 0, true).at(0);
      BatchEnergy ev(problem, {s.truth}, *vulkan, 2);
      const auto y = ev.evaluate({combo}, {&p}, 0, true).at(0);
      EXPECT_NEAR(x.total, y.total, 1e-4 * std::abs(x.total));
      double d2 = 0, n2 = 0;
      for (std::size_t i = 0; i < x.grad.size(); ++i) {
        d2 += (x.grad[i] - y.grad[i]) * (x.grad[i] - y.grad[i]);
        n2 += x.grad[i] * x.grad[i];
      }
      EXPECT_LE(std::sqrt(d2), 1e-3 * std::sqrt(n2));
      std::printf("[ info ] sigma %g: energy %.3g relative, gradient %.3g relative L2\n", sigma,
                  std::abs(x.total - y.total) / std::abs(x.total), std::sqrt(d2 / n2));
    }
  }
  // After 30 Adam steps those differences have grown (the mask term's P = [S > 0] makes the
  // path sensitive, and Adam's step is lr-sized even where a gradient is mostly rounding
  // noise): 5 % on the energy, 1 cm, 1 degree of rotation and of part motion. At 64 px: at
  // 32 px (a 10-pixel microwave) the two paths ended 25 % apart in energy. Without the blur
  // annealing (sigma_final_px2 = 0 above): annealed within these 30 steps (to a sharp blur
  // in 8 steps) the paths parted further, to another contact vertex and 9 % in energy; the
  // single evaluations above check the annealed blur.
  EXPECT_NEAR(a.energy, b.energy, 5e-2 * std::abs(a.energy));
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(a.translation_cm[k], b.translation_cm[k], 1.0);
    EXPECT_NEAR(a.dimensions_cm[k], b.dimensions_cm[k], 1.0);
    EXPECT_NEAR(a.euler_xyz_rad[k], b.euler_xyz_rad[k], 1.0 * 3.14159265358979 / 180.0);
  }
  for (std::size_t t = 0; t < a.part_motion.size(); ++t) {
    EXPECT_NEAR(a.part_motion[t], b.part_motion[t], 1.0);
  }
}

TEST(SearchDeterminism, SameInputSameOutputBitForBit) {
  SynthVideo s("trashcan", SynthPreset::Clean, 4, 6);
  SearchOptions o = quick_options(32, 8);
  o.model_id = s.truth->id;
  auto cpu = make_cpu_rasterizer(2);
  const FitResult a = fit_video(s.video, s.models, *cpu, o);
  const FitResult b = fit_video(s.video, s.models, *cpu, o);
  EXPECT_EQ(a.energy, b.energy);
  EXPECT_EQ(a.translation_cm, b.translation_cm);
  EXPECT_EQ(a.part_motion, b.part_motion);
}

// The CPU path's result does not depend on how many threads run it (each band and each
// reduction is summed in a fixed order): one thread and twelve (more than the 8 per chunk
// that change the chunking, over 64 px masks' 4 bands) give the same bits, so a fit on a
// laptop and on a many-core server agree.
TEST(SearchDeterminism, SameBitsWhateverTheThreadCount) {
  SynthVideo s("laptop", SynthPreset::D3d, 5, 3);
  SearchOptions o = quick_options(64, 6);
  FitResult r[2];
  for (int i = 0; i < 2; ++i) {
    o.threads = i == 0 ? 1 : 12;
    auto cpu = make_cpu_rasterizer(o.threads);
    r[i] = fit_video(s.video, s.models, *cpu, o);
  }
  EXPECT_EQ(r[0].energy, r[1].energy);
  EXPECT_EQ(r[0].translation_cm, r[1].translation_cm);
  EXPECT_EQ(r[0].part_motion, r[1].part_motion);
  ASSERT_EQ(r[0].combinations.size(), r[1].combinations.size());
  ASSERT_GT(r[0].combinations.size(), 1u);
  for (std::size_t c = 0; c < r[0].combinations.size(); ++c)
    EXPECT_EQ(r[0].combinations[c].selection_energy, r[1].combinations[c].selection_energy) << c;
}

// The inferred window is the change between two states of the object. A 32 x 32 mask whose
// square (side 8) grows by 2 pixels at frames 6 to 10 and is still before and after; the
// palms on the square's edge. The frames whose mask differs from both states are 6-9; widened
// by one frame at each end, 5-10: the reference's rule on this motion (both frames of every
// change). With no palm near the square at frames 9-15, the window's end is trimmed to 8.
TEST(SearchWindow, InferredWindowIsTheChangeBetweenTwoStates) {
  const uint32_t T = 16, size = 32;
  auto video = [&](uint32_t palms_leave) {
    Video v;
    v.width = v.height = 64;
    v.mask_size = int(size);
    v.body.vertex_count = 2;
    v.body.left_palm = 0;
    v.body.right_palm = 1;
    v.frames.resize(T);
    for (uint32_t t = 0; t < T; ++t) {
      const int side = 8 + 2 * int(std::clamp<uint32_t>(t, 5, 10) - 5);
      std::vector<float> mask(size * size, 0.0f);
      for (int y = 4; y < 4 + side; ++y)
        for (int x = 4; x < 4 + side; ++x) mask[std::size_t(y) * size + x] = 1.0f;
      v.masks.push_back(mask);
      HumanFrame h;
      // Full-resolution pixels (64 / 32 = 2x): on the square's right edge, or 8 mask pixels
      // right of it.
      const float x = float(4 + side + (t >= palms_leave ? 8 : 0)) * 2.0f;
      h.vertices_2d = {{x, 12.0f}, {x, 16.0f}};
      v.humans.push_back(h);
    }
    return v;
  };
  const InferredWindow w = infer_interaction_frames(video(T));
  EXPECT_EQ(w.frames, (std::vector<uint32_t>{5, 6, 7, 8, 9, 10})) << w.how;
  EXPECT_NE(w.how.find("widened by one frame"), std::string::npos) << w.how;
  EXPECT_EQ(w.how.find("trimmed"), std::string::npos) << w.how;
  const InferredWindow trimmed = infer_interaction_frames(video(9));
  EXPECT_EQ(trimmed.frames, (std::vector<uint32_t>{5, 6, 7, 8})) << trimmed.how;
  EXPECT_NE(trimmed.how.find("5-10 trimmed to 5-8"), std::string::npos) << trimmed.how;
}

TEST(SearchWindow, GtWindowNeedsJointstateAndAutoIsInferred) {
  SynthVideo s("dishwasher", SynthPreset::D3d, 12, 7);
  const InferredWindow w = infer_interaction_frames(s.video);
  const auto gt = gt_interaction_frames(*s.video.part_motion, "dishwasher");
  // Noisy masks and palms: the inferred window overlaps the truth's by most of it.
  std::size_t common = 0;
  for (uint32_t t : w.frames) common += std::count(gt.begin(), gt.end(), t);
  EXPECT_GE(double(common), 0.6 * double(gt.size())) << w.how;
  s.video.part_motion.reset();
  SearchOptions o = quick_options(32, 2);
  o.window = WindowMode::Gt;
  auto cpu = make_cpu_rasterizer(2);
  EXPECT_TRUE(test::throws_bad_input_with(
      [&] { fit_video(s.video, s.models, *cpu, o); },
      {s.video.dir.string() + ":", "--window gt", "needs jointstate.txt"}));
}

// The commands: fit writes a result that reads back, batch shards and resumes, bad options
// are refused with exit status 2. run() fails the test when the child (which inherits
// HOIFIT_VALIDATION) printed a Vulkan validation message into its log.
int run(const std::string& args, const std::filesystem::path& log, const std::string& env = "") {
  const std::string cmd =
      env + " '" + std::string(HOIFIT_BINARY) + "' " + args + " >'" + log.string() + "' 2>&1";
  const int raw = std::system(cmd.c_str());
  std::ifstream in(log);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(test::no_validation_messages(text)) << env << " hoifit " << args;
  return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
}

TEST(SearchCli, FitAndBatchWriteResultsThatReadBack) {
  SynthVideo s("oven", SynthPreset::Clean, 4, 8);
  const auto root = s.dir.path();
  const auto video = s.video.dir;
  const std::string common = " --cad '" + (root / "cad").string() +
                             "' --backend cpu --iters 3 --mask-size 32 --quiet --model " +
                             s.truth->id;
  const auto out = root / "out dir";
  ASSERT_EQ(
      run("fit '" + video.string() + "'" + common + " --out '" + out.string() + "'", root / "log"),
      0);
  const FitResult r = read_result(out / s.video.name / "result.json");
  EXPECT_EQ(r.video, s.video.name);
  EXPECT_EQ(r.category, "oven");
  EXPECT_EQ(r.backend, "cpu");
  EXPECT_EQ(r.iterations, 3u);
  EXPECT_EQ(r.part_motion.size(), 4u);
  EXPECT_EQ(r.combinations.size(), r.combination_count);
  // batch: shard 1/2 of one video is empty, shard 0/2 fits it; --resume skips it.
  const auto out2 = root / "batch";
  EXPECT_EQ(run("batch '" + (root / "videos").string() + "'" + common + " --shard 1/2 --out '" +
                    out2.string() + "'",
                root / "log"),
            0);
  EXPECT_FALSE(std::filesystem::exists(out2 / s.video.name));
  EXPECT_EQ(run("batch '" + (root / "videos").string() + "'" + common + " --shard 0/2 --out '" +
                    out2.string() + "'",
                root / "log"),
            0);
  ASSERT_TRUE(std::filesystem::exists(out2 / s.video.name / "result.json"));
  const auto written = std::filesystem::last_write_time(out2 / s.video.name / "result.json");
  EXPECT_EQ(run("batch '" + (root / "videos").string() + "'" + common + " --resume --out '" +
                    out2.string() + "'",
                root / "log"),
            0);
  EXPECT_EQ(std::filesystem::last_write_time(out2 / s.video.name / "result.json"), written);
  // Bad options: exit 2, nothing written.
  const auto out3 = root / "bad";
  for (const std::string bad : {" --iters 0", " --shard 3/2", " --window sideways",
                                " --weights mask=-1", " --mask-size 100", " --hand both"}) {
    SCOPED_TRACE(bad);
    const std::string target = bad.find("shard") != std::string::npos
                                   ? "batch '" + (root / "videos").string() + "'"
                                   : "fit '" + video.string() + "'";
    EXPECT_EQ(run(target + common + bad + " --out '" + out3.string() + "'", root / "log"), 2);
    EXPECT_FALSE(std::filesystem::exists(out3 / s.video.name / "result.json"));
  }
}

TEST(SearchCli, DeviceLostDuringFitFallsBackToTheCpuWithBackendAuto) {
  test::vulkan_rasterizer();  // the suite runs on lavapipe: no device fails the test
  SynthVideo s("microwave", SynthPreset::Clean, 4, 9);
  const auto root = s.dir.path();
  const std::string common = "fit '" + s.video.dir.string() + "' --cad '" +
                             (root / "cad").string() +
                             "' --iters 4 --mask-size 32 --quiet --model " + s.truth->id;
  // --backend vulkan: the injected loss of the device at the 3rd render is an error (exit 5).
  EXPECT_EQ(run(common + " --backend vulkan --out '" + (root / "a").string() + "'", root / "log",
                "HOIFIT_FAULT=device_lost@3"),
            5);
  EXPECT_FALSE(std::filesystem::exists(root / "a" / s.video.name / "result.json"));
  // --backend auto on device 0 (asked for, so used even when it is lavapipe): reported, the
  // video is fitted again on the CPU and finishes.
  auto log_text = [&] {
    std::ifstream in(root / "log");
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  for (const char* fault : {"device_lost@3", "oom@2"}) {
    SCOPED_TRACE(fault);
    const auto out = root / fault;
    EXPECT_EQ(run(common + " --backend auto --device 0 --out '" + out.string() + "'", root / "log",
                  "HOIFIT_FAULT=" + std::string(fault)),
              0);
    const std::string text = log_text();
    EXPECT_NE(text.find("continuing on the CPU backend"), std::string::npos) << text;
    const FitResult r = read_result(out / s.video.name / "result.json");
    EXPECT_EQ(r.backend, "cpu");
  }
  // --backend auto without a device asked for passes over a CPU implementation of Vulkan.
  bool cpu_device = false;
  for (const vk::DeviceInfo& d : vk::list_devices(-1))
    cpu_device = cpu_device || (d.chosen && d.type == "cpu");
  const auto out = root / "auto";
  EXPECT_EQ(run(common + " --backend auto --out '" + out.string() + "'", root / "log"), 0);
  const FitResult r = read_result(out / s.video.name / "result.json");
  EXPECT_EQ(r.backend, cpu_device ? "cpu" : "vulkan");
  EXPECT_EQ(log_text().find("CPU implementation") != std::string::npos, cpu_device) << log_text();
}

// The result without what differs between runs (timing).
nlohmann::json stable_result(const std::filesystem::path& path) {
  std::ifstream in(path);
  nlohmann::json j = nlohmann::json::parse(in);
  j["timing"].erase("seconds");
  j["timing"].erase("peak_rss_mb");
  return j;
}

TEST(SearchCli, BatchKilledAndResumedEndsWithTheUninterruptedResults) {
  TempDir dir;
  SynthOptions options;
  options.preset = SynthPreset::Clean;
  options.categories = {"microwave", "oven", "trashcan"};
  options.frames = 4;
  write_synth_dataset(dir.path(), options);
  const std::string common =
      "batch '" + (dir.path() / "videos").string() + "' --cad '" + (dir.path() / "cad").string() +
      "' --backend cpu --iters 15 --mask-size 32 --quiet --hand left --part 0";
  ASSERT_EQ(run(common + " --out '" + (dir.path() / "a").string() + "'", dir.path() / "log"), 0);
  // Start the same batch, SIGKILL it once its first video is written, resume.
  const auto b = dir.path() / "b";
  const auto pid_file = dir.path() / "pid";
  const std::string start = "'" + std::string(HOIFIT_BINARY) + "' " + common + " --out '" +
                            b.string() + "' >'" + (dir.path() / "log_b").string() +
                            "' 2>&1 & echo $! >'" + pid_file.string() + "'";
  ASSERT_EQ(std::system(start.c_str()), 0);
  int pid = 0;
  for (int i = 0; i < 100 && pid == 0; ++i) {
    std::ifstream in(pid_file);
    in >> pid;
    if (pid == 0) usleep(50000);
  }
  ASSERT_GT(pid, 0);
  bool killed = false;
  for (int i = 0; i < 6000; ++i) {  // up to 5 minutes
    bool any = false;
    if (std::filesystem::exists(b)) {
      for (const auto& e : std::filesystem::directory_iterator(b)) {
        any = any || std::filesystem::exists(e.path() / "result.json");
      }
    }
    if (any) {
      killed = ::kill(pid, SIGKILL) == 0;
      break;
    }
    usleep(50000);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);  // not our child (the shell's); harmless if it fails
  for (int i = 0; i < 100 && ::kill(pid, 0) == 0; ++i) usleep(20000);
  ASSERT_TRUE(killed) << "the batch ended before it could be killed";
  ASSERT_EQ(run(common + " --resume --out '" + b.string() + "'", dir.path() / "log"), 0);
  std::size_t compared = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path() / "a")) {
    const auto other = b / e.path().filename() / "result.json";
    ASSERT_TRUE(std::filesystem::exists(other)) << other;
    EXPECT_EQ(stable_result(e.path() / "result.json"), stable_result(other)) << e.path().filename();
    ++compared;
  }
  EXPECT_EQ(compared, 3u);
}

TEST(SearchCli, DemoRunsEndToEndOnATinySetting) {
  TempDir dir;
  const auto out = dir.path() / "demo";
  const auto log = dir.path() / "log";
  ASSERT_EQ(run("demo --out '" + out.string() + "' --backend cpu --categories microwave --frames 4 "
                "--iters 2 --mask-size 32 --quiet",
                log),
            0);
  std::ifstream in(log);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("| microwave |"), std::string::npos) << text;
  EXPECT_NE(text.find("Pictures:"), std::string::npos) << text;
  const auto results = std::filesystem::directory_iterator(out / "results");
  ASSERT_NE(results, std::filesystem::directory_iterator());
  const std::string video = results->path().filename().string();
  EXPECT_TRUE(std::filesystem::exists(out / "results" / video / "result.json"));
  EXPECT_TRUE(std::filesystem::exists(out / "pictures" / video / "contact_sheet.png"));
  EXPECT_TRUE(std::filesystem::exists(out / "pictures" / video / "frame_0003.png"));

  // Again in the same folder with another category: its table has this run's video only.
  ASSERT_EQ(run("demo --out '" + out.string() +
                    "' --backend cpu --categories laptop --frames 4 "
                    "--iters 2 --mask-size 32 --quiet",
                log),
            0);
  std::ifstream again(log);
  const std::string second((std::istreambuf_iterator<char>(again)),
                           std::istreambuf_iterator<char>());
  EXPECT_NE(second.find("| laptop |"), std::string::npos) << second;
  EXPECT_EQ(second.find("| microwave |"), std::string::npos) << second;
}

}  // namespace
}  // namespace hoifit
