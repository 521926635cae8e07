// hoifit: the exhaustive combination search of one video (REFERENCE.md §5), as ONE batched
// workload: every combination (CAD model x movable part x hand x contact vertex) of the
// video's category is optimised at the same time, each renderer call holding all of them x
// all frames; Adam runs on the host for all combinations at once; the lowest selection
// energy wins (energy.hpp).
//
// Interaction frames (the window the human-object terms use):
//   gt    the reference's rule on jointstate.txt (gt_interaction_frames);
//   auto  inferred from the masks and palms (window.hpp: infer_interaction_frames).
// Initialisation:
//   reference  identity rotation, (0, 0, 250) cm, motion 0, s = ratio = extent * size guess
//              (laptop 5, fridge 100, the reference's small fridge 10797: 20, else 50);
//   auto       rotation from the person's facing and ground normals (the object's front faces
//              the person, its up is the person's up); per combination, depth from its palm
//              (the palm's mean depth over the interaction frames plus half the object's
//              depth at the scale that gives the masks' box diagonal there), x and y from the
//              masks' box centre at that depth; and the part's motion following the palm:
//              closed at the window's first frame, then opened by how far the palm has
//              moved from there (a door's angle from the chord 2 r sin(theta/2), r the
//              contact vertex's distance from the hinge; a drawer's offset the distance
//              itself), in the direction the joint's range opens, clamped to the range, held
//              after the window.
//   gt         a diagnostic: as auto, but the combinations of the true model and part
//              (3d_info.txt) start at the ground truth (rotation, translation, dimensions,
//              jointstate.txt's motion; the contact curve's rotation identity, offset 0). Does
//              the energy's minimum lie at the truth, and does it beat the other models' fits?
//              Needs 3d_info.txt and jointstate.txt.
#pragma once
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hoifit/energy.hpp"
#include "hoifit/result.hpp"
#include "hoifit/window.hpp"

namespace hoifit {

enum class WindowMode { Auto, Gt };
enum class SelectionMode { ModelByMask, NoSize, Reference };
enum class InitMode { Auto, Reference, Truth };
// The modes' names (hoifit fit's --window, --selection, --init, --motion; result.json's
// settings), in enum order; the first is the default. Motion: SearchOptions::motion_steps.
inline const std::vector<std::string> kWindowNames = {"auto", "gt"};
inline const std::vector<std::string> kSelectionNames = {"model-by-mask", "no-size", "reference"};
inline const std::vector<std::string> kInitNames = {"auto", "reference", "gt"};
inline const std::vector<std::string> kMotionNames = {"reference", "steps"};

struct SearchProgress {
  uint32_t iteration = 0, iterations = 0;
  uint32_t combinations = 0, active = 0;
  double best_energy = 0;  // lowest total energy of this iteration
  double seconds = 0;
};

struct SearchOptions {
  uint32_t iterations = 200;
  double lr = 0.05;
  WindowMode window = WindowMode::Auto;
  InitMode init = InitMode::Auto;
  DepthMode depth = DepthMode::Contact;
  Weights weights;
  std::optional<std::string> model_id;  // only this CAD model
  std::optional<uint32_t> part;         // only this movable part
  std::optional<Hand> hand;             // only this hand
  std::optional<double> focal;          // fx = fy when the video has no 3d_info.txt
  // Mask term resolution: 0 = the video's masks as they are; else a size that divides the
  // video's mask size: the masks are reduced by majority over blocks (tests, quick runs).
  uint32_t mask_size = 0;
  // The mask term's blur. sigma (NDC^2, RasterOptions::sigma) is the reference's 1e-4 at
  // first; from anneal_begin to anneal_end (fractions of the iterations) it falls
  // geometrically to sigma_final_px2 squared mask pixels (sigma_final_px2 / (mask_size/2)^2
  // in NDC^2) and stays there. Why: with a dense mesh, many faces lie within the blur radius
  // of the silhouette's contour, and 1 - prod(1 - D) over them makes the soft silhouette
  // about 2 pixels wider than the object at 256 px; against a hard mask the mask term's
  // minimum is then a smaller object (measured: -6 % scale at sigma 1e-4, -0.5 % at
  // 0.016 px^2; issue 5's note). 0 (or >= sigma): no annealing, the reference's behaviour.
  // The default, 0.05 px^2 from half to three quarters of the iterations, was chosen on clean
  // videos with the true model given (4 categories, 12 frames, 128 px; issue 5's note): the
  // dimension errors fell 1.3-3x, the location errors 1.2-1.6x.
  // How the combinations are ranked (TermValues::selection is the reference's final_loss).
  //   ModelByMask (default): the model is the one whose combinations reach the lowest mask
  //     term; among its combinations (part, hand, contact vertex) the lowest selection
  //     energy without the size term wins. Ranking: the models by their lowest mask term,
  //     within a model by that selection energy. The mask term is the evidence about which
  //     model it is; the human-object terms (facing, contact, depth) and the smoothness
  //     measure how plausible a pose is, which every model's fit reaches about alike, so in
  //     a sum they add noise to the model choice: on the 9 benchmark videos
  //     (bench-accuracy.sh --videos 1, 128 px) the true model's lowest mask term was below
  //     the best wrong model's by a wider margin than its selection energy in 7 of 9, and
  //     the sum chose a wrong laptop (0.3 facing and smoothness outweighing a 2 % lower
  //     mask term) where the mask chose right.
  //   NoSize: the selection energy without its size term, over all combinations.
  //   Reference: the reference's selection energy. Its size term is a prior on the object's
  //     absolute size (ReLU(m - 0.1)^2: smaller is better) that says nothing about which
  //     model it is, and in the ranking it favours whichever model was fitted smaller: on
  //     clean synthetic videos (true part, 128 px; issue 5's note) it chose a wrong laptop
  //     whose mask term was 1.3x the true one's.
  SelectionMode selection = SelectionMode::ModelByMask;
  // The part motion outside the interaction window as steps from the window's ends
  // (FitProblem::motion_steps; false, the default: the reference's free per-frame values).
  // Off by default because it measured mixed (d3d preset, true model given, 4 videos,
  // 12 frames, 128 px; issue 5's note): motion error laptop 19.3 -> 5.2 deg, chest location
  // 5.6 -> 2.4 cm, but microwave motion 6.3 -> 9.4 deg (its inferred window began a frame
  // late, and the held frames before it took the window's first value) and fridge location
  // 0.5 -> 2.2 cm.
  bool motion_steps = false;
  // The joints of the ground normal (human.hpp's GroundMode). The reference's by default:
  // heels measured mixed (issue 5's note; 4 videos each of the clean and d3d presets, true
  // model, 12 frames, 128 px): d3d laptop orientation 40.6 -> 4.1 deg and location 77 ->
  // 10 cm, d3d chest 5.6 -> 2.2 cm, but the clean laptop fell into a bad minimum (lid
  // motion 1.2 -> 34.5 deg) and the clean fridge 0.9 -> 2.8 cm.
  GroundMode ground = GroundMode::Reference;
  // The motion rescan (hoifit's): at this fraction of the iterations, per combination, the
  // part is rendered at 7 values (search.cpp's kRescanLevels) over its joint's range in
  // every frame at once (forward only), and the frames the contact does not hold (after the
  // window's first frame: outside the window, or inside it without this hand's palm) take
  // the values that minimise their mask terms plus the smoothness between neighbours (a
  // Viterbi pass over the frames, each free frame's states its current value and the
  // levels); kept only if the whole energy falls, the motion's Adam moments then reset.
  // Why: a door that swings over its own front hardly changes the silhouette as it starts
  // to open, so where the hand does not pull it (after the hand lets go; a frame without
  // the person) the mask gradient leaves it closed. 0: off (the reference's behaviour).
  // Measured (27 benchmark videos, 128 px; README's Accuracy): location 19.6 -> 17.6 cm,
  // motion 5.01 -> 3.51 deg, dimension 4.26 -> 3.84 cm; 9 fits changed, 18 the same.
  double rescan_at = 0.4;
  double sigma = 1e-4;
  double sigma_final_px2 = 0.05;
  double anneal_begin = 0.5, anneal_end = 0.75;
  unsigned threads = 0;
  std::function<void(const SearchProgress&)> progress;
  // Set (by a signal handler): interrupted_error() after the current iteration.
  const std::atomic<bool>* stop = nullptr;
  // Tests: make combination `inject_failure` (index into the combination list) return a
  // non-finite energy from this iteration on.
  std::optional<uint32_t> inject_failure;
  uint32_t inject_failure_iteration = 0;
};

// Fits one video against the given models of its category (all of them when
// options.model_id is empty). Fills every FitResult field except backend, device and
// settings' backend keys. Throws Error (BadInput) for unusable input (no model, a model
// without movable parts, no focal length).
FitResult fit_video(const Video& video,
                    const std::vector<std::shared_ptr<const ArticulatedModel>>& models,
                    Rasterizer& rasterizer, const SearchOptions& options);

// The part of result.json's "settings" that the options alone decide, whatever the video
// (a JSON object, dumped): weights, sigma, sigma_final_px2, lr, iterations, the modes (init,
// selection, motion, ground, window, depth), rescan_at, sigma_anneal_iterations,
// mask_size_requested (0: the video's own) and the search's restrictions only_model,
// only_part, only_hand (null: all). fit_video's settings hold these keys with these values;
// batch --resume compares a finished result's with them.
std::string options_settings_json(const SearchOptions& options);

// The reference's initial size guess for a model (cm per unit extent).
double reference_size_guess(std::string_view category, std::string_view cad_id);

}  // namespace hoifit
