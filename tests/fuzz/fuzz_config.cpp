// libFuzzer entry point for the optimiser's weights config (parse_config, config.hpp): any
// input must either parse into a config whose every weight (the file's "weights" and each
// overridden category's) is a finite number >= 0 for a known category, and which reads back
// unchanged from its own JSON (config_json), or throw a clean hoifit::Error (fuzz_check.hpp);
// any other exception, crash or sanitizer report is a bug. Built and run by ctest when
// clang's libFuzzer is available (CMakeLists.txt, HOIFIT_FUZZ); all targets: scripts/fuzz.sh.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "fuzz_check.hpp"
#include "hoifit/config.hpp"
#include "hoifit/error.hpp"
#include "hoifit/video.hpp"

namespace {

bool valid(const hoifit::Weights& w) {
  for (const hoifit::WeightField& f : hoifit::kWeightFields) {
    const double v = w.*f.member;
    if (!(std::isfinite(v) && v >= 0.0)) return false;
  }
  return true;
}

bool same(const hoifit::Weights& a, const hoifit::Weights& b) {
  for (const hoifit::WeightField& f : hoifit::kWeightFields) {
    if (a.*f.member != b.*f.member) return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  constexpr std::string_view kName = "fuzz/config.json";
  hoifit::FitConfig config;
  try {
    config = hoifit::parse_config(text, kName);
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, kName);
    return 0;
  }
  if (!valid(config.weights)) std::abort();
  for (const auto& [category, weights] : config.per_category) {
    if (!hoifit::is_known_category(category) || !valid(weights)) std::abort();
  }
  // What --print-config writes reads back as the same config.
  hoifit::FitConfig again;
  try {
    again = hoifit::parse_config(hoifit::config_json(config), "fuzz/config_json");
  } catch (const hoifit::Error&) {
    std::abort();
  }
  if (!same(again.weights, config.weights) ||
      again.per_category.size() != config.per_category.size())
    std::abort();
  for (const auto& [category, weights] : config.per_category) {
    const auto it = again.per_category.find(category);
    if (it == again.per_category.end() || !same(it->second, weights)) std::abort();
  }
  return 0;
}
