// The optimiser's weights (config.hpp).
//
// Choosing the defaults. The reference publishes only an example command line
// (--hfacing 0.5 --contact 1.0 --objmask 80.0); the paper's per-category values are in an
// unpublished spreadsheet. The remaining weights were set so that each term, at a typical
// error on the synthetic benchmark (`hoifit synth --preset d3d`), is of the same order as
// the mask term at a mask IoU of about 0.8, and then checked on the clean and d3d videos
// (see the notes of issue 5 for the runs and figures).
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

void set_weight(Weights& weights, std::string_view key, double value, const std::string& where) {
  const WeightField* field = find_field(key);
  if (field == nullptr) {
    throw bad_input(where + ": unknown weight '" + std::string(key) + "' (known: " +
                    field_names() + ")");
  }
  if (!std::isfinite(value) || value < 0.0) {
    throw bad_input(where + ": weight '" + std::string(key) + "' must be a finite number >= 0");
  }
  weights.*(field->member) = value;
}

void apply_object(Weights& weights, const nlohmann::json& object, const std::string& where) {
  if (!object.is_object()) throw bad_input(where + ": must be an object of weights");
  for (const auto& [key, value] : object.items()) {
    if (!value.is_number()) {
      throw bad_input(where + "." + key + ": must be a number");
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
  } catch (const nlohmann::json::parse_error& e) {
    throw bad_input(file + ": not valid JSON (" + e.what() + ")");
  }
  if (!root.is_object()) throw bad_input(file + ": must be a JSON object");
  FitConfig config = default_config();
  for (const auto& [key, value] : root.items()) {
    if (key != "weights" && key != "categories" && key != "comment") {
      throw bad_input(file + ": unknown key '" + key +
                      "' (known: weights, categories, comment)");
    }
  }
  if (root.contains("weights")) apply_object(config.weights, root["weights"], file + ": weights");
  if (root.contains("categories")) {
    const nlohmann::json& categories = root["categories"];
    if (!categories.is_object()) throw bad_input(file + ": categories must be an object");
    for (const auto& [category, object] : categories.items()) {
      if (!is_known_category(category)) {
        throw bad_input(file + ": categories: unknown category '" + category + "'");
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
      throw bad_input("--weights: '" + item + "' is not NAME=VALUE");
    }
    const std::string key = item.substr(0, eq);
    const std::string text = item.substr(eq + 1);
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || end == nullptr || *end != '\0') {
      throw bad_input("--weights: '" + text + "' is not a number (for " + key + ")");
    }
    set_weight(weights, key, value, "--weights");
  }
}

}  // namespace hoifit
