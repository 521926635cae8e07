// libFuzzer entry point for the OBJ reader: any input must either parse into a consistent
// mesh or throw a clean hoifit::Error (fuzz_check.hpp); any other exception, crash or
// sanitizer report is a bug.
// Built and run by ctest when clang's libFuzzer is available (CMakeLists.txt, HOIFIT_FUZZ); by
// hand:
//   clang++ -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -Iinclude \
//     tests/fuzz/fuzz_obj.cpp src/io/obj.cpp src/io/fileio.cpp -o fuzz_obj
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "fuzz_check.hpp"
#include "hoifit/error.hpp"
#include "hoifit/obj.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  hoifit::ObjMesh mesh;
  try {
    mesh = hoifit::parse_obj(text, "fuzz.obj", {.require_faces = false});
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, "fuzz.obj");
    return 0;
  }
  for (const auto& p : mesh.positions) {
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) std::abort();
  }
  for (const auto& t : mesh.triangles) {
    for (const std::uint32_t v : t) {
      if (v >= mesh.positions.size()) std::abort();
    }
  }
  return 0;
}
