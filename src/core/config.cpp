// The optimiser's weights (config.hpp).
//
// Choosing the defaults. The reference publishes only an example command line
// (--hfacing 0.5 --contact 1.0 --objmask 80.0); the paper's per-category values are in an
// unpublished spreadsheet. mask 80 and facing 0.5 are kept from it. The rest were compared on
// synthetic videos with the true model given (`hoifit synth --preset d3d --categories
// refrigerator,storage_revolute,microwave,dishwasher --frames 12 --seed 11`, then
// `hoifit fit VIDEO --model ID --mask-size 64 --backend cpu`, errors as REFERENCE.md §6:
// orientation deg / location cm / motion deg / dimension cm):
//   contact 1, depth 1, size 0.1:   dishwasher 1.7/10.4/25.9/3.5, microwave 10.5/19.3/51.2/12.0,
//                                   refrigerator 5.1/9.3/9.1/4.1, storage_revolute 49/88/47/59
//   contact 20, depth 10, size 0.01: dishwasher 0.4/17.0/0.8/5.7, microwave 19.4/13.6/49.8/3.7,
//                                   refrigerator 5.4/5.1/8.5/3.7, storage_revolute 11/4.3/15/5.9
// The second set is better on three of these four noisy videos, but on clean videos
// (tests/test_search.cpp SearchFit, 10 frames) it misses the 5 cm location bar (7.1 cm
// refrigerator, 9.7 cm drawer chest) that the first set meets (both within 5 cm), so the
// defaults stay the first set (the reference's example plus depth 1, size 0.1, centre 0.01,
// range/pitch/roll/smooth 1) until scripts/bench-accuracy.sh has been run over the whole
// benchmark; `--weights contact=20,depth=10,size=0.01` gives the second.
// aspect 0.3 (hoifit's term, not the reference's) and the blur annealing (search.hpp) were
// chosen on clean videos with the true model (`hoifit synth --preset clean --categories
// refrigerator,storage_prismatic,laptop,microwave --frames 12 --seed 3`, `hoifit fit VIDEO
// --model ID --part K --mask-size 128 --backend cpu`), location / dimension cm:
//   no annealing, aspect 0:   fridge 7.1/5.4, microwave 11.1/8.0, laptop 5.4/2.4, chest 12.3/12.8
//   annealing, aspect 0:      fridge 4.4/1.6, microwave  5.0/3.4, laptop 0.9/0.7, chest 11.9/11.0
//   annealing, aspect 0.1:    fridge 2.5/1.0, microwave  5.3/2.3, laptop 1.7/0.4, chest  7.2/3.7
//   annealing, aspect 0.3:    fridge 4.8/1.8, microwave  4.1/2.0, laptop 0.3/0.3, chest  5.9/2.4
//   annealing, aspect 1:      fridge 4.1/1.7, microwave  7.7/3.0, laptop 3.2/0.3, chest  3.8/1.4
// (the "annealing" rows include the smoothness change of energy.cpp; four videos only).
// Again after the synthetic objects were drawn around their model's own size (90840a7;
// the same command), location / dimension cm, and depth (the same with aspect 0.3):
//   aspect 0:    fridge 5.2/2.2, microwave 4.8/1.2, laptop 1.2/0.6, chest 6.5/1.9
//   aspect 0.1:  fridge 0.8/0.8, microwave 4.8/1.2, laptop 3.2/0.5, chest 5.2/1.4
//   aspect 0.3:  fridge 0.9/0.6, microwave 4.2/1.1, laptop 0.3/0.6, chest 4.9/1.2
//   + depth 10:  fridge 1.2/0.7, microwave 0.2/0.1, laptop 4.8/0.5, chest 1.5/0.6
// and on the d3d preset of the same videos (`--preset d3d`), location cm, depth 1 / 3 / 10:
// fridge 0.5/5.1/2.7, microwave 2.2/3.3/7.5, laptop 76.7/75.7/16.2, chest 5.6/5.9/2.5: no
// clear winner, so depth stays 1.
// With the contact term's rigid curve transform (R_c, t_c) the contact term fixes only the
// shape of the hand's path, and the depth term (palm against contact vertex, energy.hpp's
// DepthMode::Contact) the distance.
#include "hoifit/config.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/video.hpp"

namespace hoifit {
namespace {

const WeightField* find_field(std::string_view name) {
  for (const WeightField& field : kWeightFields) {
    if (field.name == name) return &field;
  }
  return nullptr;
}

std::string field_names() {
  std::string names;
  for (const WeightField& field : kWeightFields) {
    if (!names.empty()) names += ", ";
    names += field.name;
  }
  return names;
}

// The weight named `key`; names from the file or the command line are echoed quoted
// (quote_excerpt), so that a name holding a newline cannot break the one-line message.
const WeightField& known_field(std::string_view key, const std::string& where) {
  const WeightField* field = find_field(key);
  if (field == nullptr) {
    throw bad_input(where + ": unknown weight " + quote_excerpt(key) + " (known: " +
                    field_names() + ")");
  }
  return *field;
}

void set_weight(Weights& weights, std::string_view key, double value, const std::string& where) {
  const WeightField& field = known_field(key, where);
  if (!std::isfinite(value) || value < 0.0) {
    throw bad_input(where + ": weight " + quote_excerpt(key) + " must be a finite number >= 0");
  }
  weights.*(field.member) = value;
}

void apply_object(Weights& weights, const nlohmann::json& object, const std::string& where) {
  if (!object.is_object()) throw bad_input(where + ": must be an object of weights");
  for (const auto& [key, value] : object.items()) {
    if (!value.is_number()) {
      known_field(key, where);
      throw bad_input(where + ": weight " + quote_excerpt(key) + " must be a number");
    }
    set_weight(weights, key, value.get<double>(), where);
  }
}

nlohmann::json weights_json(const Weights& weights) {
  nlohmann::json object = nlohmann::json::object();
  for (const WeightField& field : kWeightFields) {
    object[std::string(field.name)] = weights.*(field.member);
  }
  return object;
}

}  // namespace

Weights FitConfig::for_category(std::string_view category) const {
  const auto it = per_category.find(std::string(category));
  return it == per_category.end() ? weights : it->second;
}

FitConfig default_config() {
  FitConfig config;
  // Laptops: no pitch/roll prior in the reference (it is skipped for them in the energy).
  return config;
}

FitConfig parse_config(std::string_view text, std::string_view name) {
  const std::string file(name);
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, or out_of_range for 1e999
    throw bad_input(file + ": not valid JSON (" + e.what() + ")");
  }
  if (!root.is_object()) throw bad_input(file + ": must be a JSON object");
  FitConfig config = default_config();
  for (const auto& [key, value] : root.items()) {
    if (key != "weights" && key != "categories" && key != "comment") {
      throw bad_input(file + ": unknown key " + quote_excerpt(key) +
                      " (known: weights, categories, comment)");
    }
  }
  if (root.contains("weights")) apply_object(config.weights, root["weights"], file + ": weights");
  if (root.contains("categories")) {
    const nlohmann::json& categories = root["categories"];
    if (!categories.is_object()) throw bad_input(file + ": categories must be an object");
    for (const auto& [category, object] : categories.items()) {
      if (!is_known_category(category)) {
        throw bad_input(file + ": categories: unknown category " + quote_excerpt(category));
      }
      Weights weights = config.weights;
      apply_object(weights, object, file + ": categories." + category);
      config.per_category[category] = weights;
    }
  }
  return config;
}

FitConfig read_config(const std::filesystem::path& path) {
  return parse_config(read_file(path, 1 << 20), path.string());
}

std::string config_json(const FitConfig& config) {
  nlohmann::json root;
  root["weights"] = weights_json(config.weights);
  nlohmann::json categories = nlohmann::json::object();
  for (const auto& [category, weights] : config.per_category) {
    categories[category] = weights_json(weights);
  }
  root["categories"] = categories;
  return root.dump(2);
}

void apply_weight_overrides(Weights& weights, std::string_view overrides) {
  std::string item;
  std::stringstream stream{std::string(overrides)};
  while (std::getline(stream, item, ',')) {
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos) {
      throw bad_input("--weights: " + quote_excerpt(item) + " is not NAME=VALUE");
    }
    const std::string key = item.substr(0, eq);
    const std::string text = item.substr(eq + 1);
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || end == nullptr || *end != '\0') {
      throw bad_input("--weights: " + quote_excerpt(text) + " is not a number (for " +
                      quote_excerpt(key) + ")");
    }
    set_weight(weights, key, value, "--weights");
  }
}

}  // namespace hoifit
