// libFuzzer entry point for the .npy reader: any input must either parse into a consistent
// NpyArray or throw a clean hoifit::Error (fuzz_check.hpp); any other exception, crash or
// sanitizer report is a bug.
// Built and run by ctest when clang's libFuzzer is available (CMakeLists.txt, HOIFIT_FUZZ); by
// hand:
//   clang++ -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -Iinclude \
//     tests/fuzz/fuzz_npy.cpp src/io/npy.cpp src/io/fileio.cpp -o fuzz_npy
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "fuzz_check.hpp"
#include "hoifit/error.hpp"
#include "hoifit/npy.hpp"

namespace {

// Runs one conversion; a refused conversion is an Error, never anything else.
template <class F>
void allow_error(F&& f) {
  try {
    f();
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, "fuzz.npy");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  hoifit::NpyArray arr;
  try {
    arr = hoifit::parse_npy(bytes, "fuzz.npy");
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, "fuzz.npy");
    return 0;
  }
  if (arr.bytes.size() != arr.size() * hoifit::dtype_size(arr.dtype)) std::abort();
  allow_error([&] { arr.as<bool>(); });
  allow_error([&] { arr.as<std::uint8_t>(); });
  allow_error([&] { arr.as<std::int32_t>(); });
  allow_error([&] { arr.as<std::int64_t>(); });
  allow_error([&] { arr.as<float>(); });
  allow_error([&] { arr.as<double>(); });
  allow_error([&] { hoifit::require_finite(arr, "fuzz.npy"); });
  allow_error([&] { hoifit::expect_shape(arr, {-1, 3}, "fuzz.npy"); });
  return 0;
}
