// libFuzzer entry point for the motion.json reader: any input must either parse into
// entries with unit axes, finite ordered limits, or throw a clean hoifit::Error
// (fuzz_check.hpp); any other exception, crash or sanitizer report is a bug. Built and run by ctest
// when clang's libFuzzer is available (CMakeLists.txt, HOIFIT_FUZZ).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "fuzz_check.hpp"
#include "hoifit/cad.hpp"
#include "hoifit/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    for (const hoifit::MotionEntry& e : hoifit::parse_motion_json(text, "fuzz/motion.json")) {
      if (!e.joint) continue;
      const auto& j = *e.joint;
      const double n =
          std::sqrt(j.axis[0] * j.axis[0] + j.axis[1] * j.axis[1] + j.axis[2] * j.axis[2]);
      if (!(std::abs(n - 1.0) < 1e-6) || !(j.lower <= j.upper) || !std::isfinite(j.lower) ||
          !std::isfinite(j.upper))
        std::abort();
    }
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, "fuzz/motion.json");
  }
  return 0;
}
