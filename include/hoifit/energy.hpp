// hoifit: the D3D-HOI energy of a combination (REFERENCE.md §4), evaluated for many
// combinations at once, with analytic gradients.
//
// A combination is (CAD model, movable part, hand, contact vertex). Its parameters, in one
// flat vector (ParamLayout), are those of the reference (REFERENCE.md §2, §5):
//   r6[6]   object rotation, 6D (first two rows of R, pose.hpp)
//   xs[3]   object translation / 100 (x = 100 xs cm)
//   m[3]    per-axis scale multipliers: s = m ⊙ ratio (ratio from the initial size guess)
//   rc6[6]  contact-curve rotation R_c, 6D
//   tc[3]   contact-curve offset (5 tc cm)
//   th[T]   per-frame part motion: radians (revolute) or cm / 100 (prismatic)
//
// The terms, with w_* the weights (config.hpp), n = 1 / (0.5 (W + H)) in full-resolution
// pixels, I the interaction frames, H the frames with a person, T the frame count:
//   mask     w E_m over all frames and pixels (the renderer, raster.hpp)
//   facing   w [mean_{I∩H} (1 - cos(f_t, R e_z)) + mean_H (1 - cos(g_t, R (0,-1,0)))]
//            for every category. The reference's code takes a laptop's two directions from
//            fixed vertex indices of its two PartNet laptops (10213, 9968: base centre minus
//            a front vertex, a top vertex minus the base centre), which no other model has;
//            hoifit uses the model frame's axes, the same directions where a laptop's frame
//            is aligned with its base (the synthetic laptops'; not checked on PartNet's)
//   contact  w n mean_{t ∈ I∩H, k} (R_c P_t + 5 tc - Q_t)_k^2   P_t the posed contact vertex,
//            Q_t the palm (cm)
//   center   w n ((y* - ybar)^2 + (x* - xbar)^2), the mean projection of all vertices of all
//            frames (full-resolution pixels; the padded axis's mean, ybar when W > H, else
//            xbar, shifted by the reference's padding offset (max(W,H) - min(W,H)) / 2 - 1:
//            FitProblem::center_pad_x/y) against the mean box centre of the non-empty
//            masks; only while iteration <= iterations / 2
//   range    w mean_t (ReLU(lower - th_t) + ReLU(th_t - upper)), limits as motion.json
//            stores them (radians; prismatic: model units, compared with the raw th as the
//            reference does)
//   depth    w mean_{I∩H} (z_h^t / 100 - xs_z)^2 (DepthMode::Reference: the body's root
//            against the object's origin, which sit about a metre apart when a person
//            opens a fridge: the term pulls the object towards the camera, and it shrinks to
//            keep its silhouette), or, by default (DepthMode::Contact), the palm's depth
//            against the posed contact vertex's, (Q_t,z - P_t,z)^2 / 100^2: where the hand
//            touches the object, their depths agree
//   pitch    w ReLU(-alpha - 0.2)^2, roll: w ReLU(|gamma| - 0.2)^2, (alpha, beta, gamma) the
//            XYZ Euler angles of R; neither for laptops
//   smooth   w mean_{t ∈ [0, T-2], not both t, t+1 ∈ I} (th_t - th_{t+1})^2 (the steps
//            into and out of the window count; FitProblem::smooth_step)
//   size     w mean_k ReLU(m_k - 0.1)^2; only while iteration > iterations / 2
// A mean over an empty set is 0 (the reference would give NaN). The human fit is solved
// before (human.hpp) and is not part of a combination's energy.
//
// selection = mask + 0.3 contact + depth + range + smooth + pitch + roll + size + 0.3 facing
// (weighted; centre and human excluded), the reference's final_loss; the search leaves size
// out by default (SearchOptions::selection). Every term is computed
// at every evaluation; the iteration windows only decide which enter `total` and the gradient.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hoifit/body.hpp"
#include "hoifit/config.hpp"
#include "hoifit/human.hpp"
#include "hoifit/model.hpp"
#include "hoifit/pose.hpp"
#include "hoifit/raster.hpp"
#include "hoifit/video.hpp"

namespace hoifit {

struct ParamLayout {
  static constexpr std::size_t kR6 = 0, kX = 6, kScale = 9, kContactR6 = 12, kContactT = 18,
                               kMotion = 21;
  static constexpr std::size_t size(std::size_t frames) { return kMotion + frames; }
};

struct Combination {
  uint32_t model = 0;  // index into the problem's models
  uint32_t part = 0;   // movable part (= its joint index)
  Hand hand = Hand::Left;
  uint32_t contact_vertex = 0;  // merged vertex index
  std::array<double, 3> ratio{1, 1, 1};  // s = m ⊙ ratio
};

// The per-term values of one evaluation (weighted).
struct TermValues {
  double mask = 0, facing = 0, contact = 0, center = 0, range = 0, depth = 0, pitch = 0,
         roll = 0, smooth = 0, size = 0, aspect = 0;
  // with_size false: without the size term (SearchOptions::selection).
  double selection(bool with_size = true) const {
    return mask + 0.3 * contact + depth + range + smooth + pitch + roll +
           (with_size ? size : 0.0) + 0.3 * facing;
  }
};
// Name/value pairs of TermValues, in a fixed order (for results and logs).
std::vector<std::pair<std::string, double>> term_list(const TermValues& terms);

// Everything about a video that stays fixed while the combinations are optimised.
enum class DepthMode { Contact, Reference };
// Its names (hoifit fit --depth, result.json's settings), in enum order; the first is the
// default.
inline const std::vector<std::string> kDepthNames = {"contact", "reference"};

struct FitProblem {
  std::string category;
  DepthMode depth_mode = DepthMode::Contact;
  uint32_t frames = 0;
  int width = 0, height = 0;      // full resolution
  PinholeCamera camera;           // full resolution, principal point at the frame centre
  uint32_t mask_size = 0;
  std::vector<std::vector<float>> masks;  // per frame, mask_size^2 values in {0, 1}
  std::array<float, 4> mask_K{};  // fx, fy, cx, cy at mask resolution (square-padded)
  double normalize = 1.0;         // 1 / (0.5 (W + H))
  // The reference's new_s = (max(W, H) - min(W, H)) / 2 - 1, added to the projected
  // vertices' mean on the padded axis as the reference does (y when W > H, else x: a
  // portrait or square frame's): the centre term compares it with the masks' box centre in
  // padded pixels.
  double center_pad_x = 0, center_pad_y = 0;
  std::optional<std::array<double, 2>> mask_center;  // x*, y* (padded full resolution)
  std::vector<uint32_t> interaction;  // I
  std::vector<bool> in_interaction;   // per frame
  HumanTrack human;
  bool laptop = false;
  Weights weights;
  uint32_t iterations = 200;  // for the centre/size windows
  // Whether the centre term (the first half of the iterations) and the size term (the second)
  // enter the total energy and the gradient at this iteration.
  bool center_on(uint32_t iteration) const { return iteration <= iterations / 2; }
  bool size_on(uint32_t iteration) const { return iteration > iterations / 2; }
  // Whether the smoothness term counts the step (t, t + 1): every step not inside the
  // interaction window (not both frames in it); smooth_steps() counts them (its mean's n).
  bool smooth_step(uint32_t t) const { return !(in_interaction[t] && in_interaction[t + 1]); }
  uint32_t smooth_steps() const {
    uint32_t n = 0;
    for (uint32_t t = 0; t + 1 < frames; ++t) n += smooth_step(t) ? 1 : 0;
    return n;
  }
  // The mask term's blur (RasterOptions::sigma, NDC^2 units): `sigma` (the reference's 1e-4)
  // until iteration anneal_begin, then geometrically down to sigma_final at anneal_end, held
  // after it (sigma_final == sigma: no annealing). See SearchOptions::sigma_final_px2.
  double sigma = 1e-4;
  double sigma_final = 1e-4;
  uint32_t anneal_begin = 0, anneal_end = 0;
  double mask_sigma(uint32_t iteration) const;
  // The part motion outside the interaction window as steps (hoifit's; false: the
  // reference's free per-frame values). With it, the parameter of a frame after the window
  // is its step from the frame before, and of a frame before the window its step to the
  // frame after: th_t = th_last + sum_{last < s <= t} d_s, th_t = th_first + sum_{t <= s <
  // first} d_s. The part then holds where the hand left it (all steps 0) unless the mask says
  // otherwise: a frame whose part lies beyond the blur radius of its mask has no mask
  // gradient of its own, and as a free value it stayed at a local minimum of the mask term
  // while the window's last frame opened (a fridge door fitted 20 deg for 84). No effect
  // without a window. BatchEnergy::evaluate takes and returns the raw parameters;
  // resolve_motion gives the per-frame motion.
  bool motion_steps = false;
};

// The per-frame part motion of raw parameters (FitProblem::motion_steps): the parameters
// with their motion entries replaced by th_t; the identity when motion_steps is off or
// there is no window. raw_motion is its inverse.
std::vector<double> resolve_motion(const FitProblem& problem, const std::vector<double>& params);
std::vector<double> raw_motion(const FitProblem& problem, const std::vector<double>& resolved);

// Builds the problem from a loaded video: the camera (fx, fy given: 3d_info.txt's focal, or
// the user's), masks' box centre, the human track (fit_human, unless given), and the
// interaction frames.
FitProblem make_video_problem(const Video& video, double fx, double fy,
                              const std::vector<uint32_t>& interaction, const Weights& weights,
                              uint32_t iterations, std::optional<HumanTrack> human = std::nullopt);

// The mean box centre of the non-empty masks in padded full-resolution pixels, as the
// reference computes it (nearest upscaling, cv2.boundingRect, int(x + w / 2)); nullopt when
// every mask is empty.
std::optional<std::array<double, 2>> masks_box_center(const std::vector<std::vector<float>>& masks,
                                                      uint32_t mask_size, int padded_side);

// The reference's interaction frames from ground-truth part motion (degrees or cm): frames t
// and t+1 wherever |motion_t - motion_{t+1}| > 2 (0.5 for storage_prismatic).
std::vector<uint32_t> gt_interaction_frames(const std::vector<double>& motion,
                                            std::string_view category);

// Evaluates many combinations of one video at once: one renderer call for all
// combinations x all frames.
class BatchEnergy {
 public:
  // models: the problem's CAD models (Combination::model indexes them). The rasterizer's
  // scene is set here (all models, all masks).
  BatchEnergy(const FitProblem& problem,
              std::vector<std::shared_ptr<const ArticulatedModel>> models, Rasterizer& rasterizer,
              unsigned threads = 0);
  ~BatchEnergy();

  struct Evaluation {
    double total = 0;  // the terms active at this iteration
    TermValues terms;
    std::vector<double> grad;  // d total / d params (when asked)
    std::vector<double> frame_mask;  // the mask term's share of each frame (they sum to it)
    bool finite = true;        // false: a non-finite energy or gradient
  };
  // params[c]: the parameter vector of combos[c]. iteration: 0-based (for the windows).
  std::vector<Evaluation> evaluate(const std::vector<Combination>& combos,
                                   const std::vector<const std::vector<double>*>& params,
                                   uint32_t iteration, bool gradients);

  // rest_terms and frame_pose take resolved parameters (resolve_motion).
  // The non-mask terms of one combination in double, with their gradient added to `grad`
  // (sized like params), given the sums of the projected vertices over all frames (for the
  // centre term; `center_grad` receives dE/d(sum u), dE/d(sum v)). Public for the gradient
  // tests.
  TermValues rest_terms(const Combination& combo, const std::vector<double>& params,
                        const std::array<double, 2>& projected_sums, uint32_t iteration,
                        std::vector<double>* grad, std::array<double, 2>* center_grad) const;

  // The pose of combination `combo` at frame t (cm, radians) from its parameters.
  ObjectPose frame_pose(const Combination& combo, const std::vector<double>& params,
                        uint32_t frame) const;
  const ArticulatedModel& model(uint32_t index) const { return *models_.at(index); }

 private:
  std::vector<Evaluation> evaluate_resolved(
      const std::vector<Combination>& combos, const std::vector<const std::vector<double>*>& params,
      uint32_t iteration, bool gradients, const std::optional<std::pair<uint32_t, uint32_t>>& span);
  struct Impl;
  const FitProblem& problem_;
  std::vector<std::shared_ptr<const ArticulatedModel>> models_;
  Rasterizer& rasterizer_;
  std::unique_ptr<Impl> impl_;
};

// XYZ Euler angles (alpha, beta, gamma) of R = Rx(alpha) Ry(beta) Rz(gamma), as PyTorch3D's
// matrix_to_euler_angles(R, "XYZ").
std::array<double, 3> euler_xyz(const Mat3d& rotation);
Mat3d rotation_from_euler_xyz(double alpha, double beta, double gamma);

}  // namespace hoifit
