// libFuzzer entry point for the result.json reader (parse_result_text, result.hpp), which
// eval, render and batch --resume use on files that may be truncated, hand-edited or
// another tool's: any input must either parse into a result whose per-frame lists have one
// entry per frame, whose frame indices are in range and whose settings are a JSON object
// (what those readers index by), or throw a clean hoifit::Error (fuzz_check.hpp); any other
// exception, crash or sanitizer report is a bug. Built and run by ctest when clang's
// libFuzzer is available (CMakeLists.txt, HOIFIT_FUZZ); all targets: scripts/fuzz.sh.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "fuzz_check.hpp"
#include "hoifit/error.hpp"
#include "hoifit/result.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string name = "fuzz/result.json";
  hoifit::FitResult r;
  try {
    r = hoifit::parse_result_text(text, name);
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, name);
    return 0;
  }
  if (r.part_motion.size() != r.frames || r.human_translation_cm.size() != r.frames) std::abort();
  for (std::uint32_t t : r.interaction_frames)
    if (t >= r.frames) std::abort();
  if (r.gt_window) {
    for (std::uint32_t t : *r.gt_window)
      if (t >= r.frames) std::abort();
  }
  if (r.backend != "cpu" && r.backend != "vulkan") std::abort();
  if (r.motion_unit != "deg" && r.motion_unit != "cm") std::abort();
  if (r.window_source != "auto" && r.window_source != "gt") std::abort();
  if (!hoifit::flat_settings(r.settings_json)) std::abort();
  return 0;
}
