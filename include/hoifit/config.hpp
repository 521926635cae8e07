// hoifit: the optimiser's weights (REFERENCE.md §4), per category, from a JSON config file.
//
// The file (hoifit fit --config F; `hoifit fit --print-config` prints the defaults):
//
//   {
//     "weights": {"mask": 80, "contact": 1, ...},      every category; any subset of the names
//     "categories": {                                   per-category overrides of "weights"
//       "laptop": {"mask": 120},
//       ...
//     }
//   }
//
// Precedence: built-in defaults < the file's "weights" < its "categories" section of the
// video's category < --weights NAME=VALUE,... on the command line. An unknown key, an
// unknown category, a value that is not a finite number >= 0 is Error (BadInput)
// "<file>: <problem>".
//
// The terms (REFERENCE.md §4; the reference's command-line names in brackets):
//   mask [objmask]   soft-silhouette mask term E_m (0.3/0.6/0.1 form)
//   human [smpl]     human fit (reprojection of the scaled body mesh; solved once per video)
//   facing [hfacing] orientation: facing (interaction frames) + ground (all frames with a person)
//   contact          object contact vertex curve vs the palm curve, interaction frames
//   center           2D centroid of the projected object vs the masks' box centre (first half)
//   range            ReLU outside the joint's limits
//   depth            (z_human - z_object)^2 over interaction frames (in metres^2)
//   pitch [alpha]    ReLU(-pitch - 0.2)^2 (not laptops)
//   roll [gamma]     ReLU(|roll| - 0.2)^2 (not laptops)
//   smooth           squared frame-to-frame part motion change outside interaction frames
//   size             ReLU(scale multiplier - 0.1)^2 (second half)
//   aspect           NOT in the reference: sum_k (log m_k - mean_j log m_j)^2 over the three
//                    scale multipliers m (all iterations), a prior toward the CAD model's own
//                    proportions (0: off, the reference). The silhouette of an object seen
//                    from the front barely constrains its depth: without it, a drawer chest
//                    came out 21 cm deep instead of 52 (issue 5's note).
//
// How the defaults were chosen: mask 80, facing 0.5 and contact 1 are the reference's
// published example; src/core/config.cpp lists the measurements made so far on the synthetic
// benchmark (a first comparison, not yet a tuning over the whole benchmark).
#pragma once
#include <array>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>

namespace hoifit {

struct Weights {
  double mask = 80.0;
  double human = 1.0;
  double facing = 0.5;
  double contact = 1.0;
  double center = 0.01;
  double range = 1.0;
  double depth = 1.0;
  double pitch = 1.0;
  double roll = 1.0;
  double smooth = 1.0;
  double size = 0.1;
  double aspect = 0.3;
};

struct WeightField {
  std::string_view name;
  double Weights::*member;
};
inline constexpr std::array<WeightField, 12> kWeightFields = {{
    {"mask", &Weights::mask},
    {"human", &Weights::human},
    {"facing", &Weights::facing},
    {"contact", &Weights::contact},
    {"center", &Weights::center},
    {"range", &Weights::range},
    {"depth", &Weights::depth},
    {"pitch", &Weights::pitch},
    {"roll", &Weights::roll},
    {"smooth", &Weights::smooth},
    {"size", &Weights::size},
    {"aspect", &Weights::aspect},
}};

struct FitConfig {
  Weights weights;                              // all categories
  std::map<std::string, Weights> per_category;  // complete weights of the overridden categories
  Weights for_category(std::string_view category) const;
};

FitConfig default_config();
// Parses a config file's text on top of default_config(); `name` prefixes error messages.
FitConfig parse_config(std::string_view text, std::string_view name);
FitConfig read_config(const std::filesystem::path& path);
// The config as JSON text (every weight, every overridden category).
std::string config_json(const FitConfig& config);
// Applies "name=value,name=value" (the --weights option) to `weights`. Error (BadInput)
// "--weights: ..." for an unknown name or a bad value.
void apply_weight_overrides(Weights& weights, std::string_view overrides);

}  // namespace hoifit
