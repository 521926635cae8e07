// libFuzzer entry point for the ground-truth text readers of a video folder: 3d_info.txt
// (and jointstate.txt, its companion, on the same input). Any input must either parse into
// an annotation whose numbers are finite and in range, or throw a clean hoifit::Error
// (fuzz_check.hpp); any other exception, crash or sanitizer report is a bug. (jointstate.txt
// also has a target of its own, fuzz_jointstate.cpp, which checks the values it reads.)
// Built and run by ctest when clang's libFuzzer is available (CMakeLists.txt, HOIFIT_FUZZ);
// by hand:
//   clang++-14 -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -Iinclude -Isrc \
//     tests/fuzz/fuzz_3d_info.cpp src/io/video.cpp src/io/body.cpp src/io/npy.cpp \
//     src/io/obj.cpp src/io/fileio.cpp src/io/image.cpp src/io/image_stb.cpp -o fuzz_3d_info
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "fuzz_check.hpp"
#include "hoifit/error.hpp"
#include "hoifit/video.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const hoifit::ObjectAnnotation a = hoifit::parse_3d_info(text, "fuzz/3d_info.txt");
    const double finite[] = {
        a.pitch, a.yaw, a.roll, a.translation_m[0], a.translation_m[1], a.translation_m[2]};
    for (const double v : finite) {
      if (!std::isfinite(v)) std::abort();
    }
    for (const double v : a.dimensions_cm) {
      if (!(std::isfinite(v) && v > 0)) std::abort();
    }
    if (!(std::isfinite(a.focal_x) && a.focal_x > 0 && std::isfinite(a.focal_y) && a.focal_y > 0)) {
      std::abort();
    }
    if (a.cad_model_id.empty() ||
        a.cad_model_id.find_first_not_of("0123456789") != std::string::npos) {
      std::abort();
    }
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, "fuzz/3d_info.txt");
  }
  try {
    for (const double v : hoifit::parse_jointstate(text, "fuzz/jointstate.txt")) {
      if (!std::isfinite(v)) std::abort();
    }
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, "fuzz/jointstate.txt");
  }
  return 0;
}
