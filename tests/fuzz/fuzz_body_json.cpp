// libFuzzer entry point for the body.json reader (parse_body_json, body.hpp): any input
// must either parse into a layout that validate_body_layout accepts (every index within its
// count, positive finite heights) or throw a clean hoifit::Error (fuzz_check.hpp); any
// other exception, crash or sanitizer report is a bug. Built and run by ctest when clang's
// libFuzzer is available (CMakeLists.txt, HOIFIT_FUZZ); all targets: scripts/fuzz.sh.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "fuzz_check.hpp"
#include "hoifit/body.hpp"
#include "hoifit/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  constexpr std::string_view kName = "fuzz/body.json";
  hoifit::BodyLayout b;
  try {
    b = hoifit::parse_body_json(text, kName);
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, kName);
    return 0;
  }
  // What the readers of smplv2d/joints3d rely on, checked without validate_body_layout.
  if (b.left_palm >= b.vertex_count || b.right_palm >= b.vertex_count) std::abort();
  for (const hoifit::BodyJointField& f : hoifit::kBodyJointFields) {
    if (b.joints.*f.member >= b.joint_count) std::abort();
  }
  const double scale = b.scale_to_cm();
  if (!(std::isfinite(b.height_cm) && b.height_cm > 0 && std::isfinite(b.reference_height) &&
        b.reference_height > 0 && std::isfinite(scale)))
    std::abort();
  try {
    hoifit::validate_body_layout(b, kName);
  } catch (const hoifit::Error&) {
    std::abort();  // parse_body_json returned a layout it should have refused
  }
  return 0;
}
