// The kernels/ math compiled as C++: the same source the shaders use (see
// kernels/prelude.glsl). kernels::f is the float instantiation (what the Vulkan shaders
// compute), kernels::d the double one (reference for gradient checks). The boundary structs
// of kernels/raster_types.glsl are compiled once, in float, with their layout checked.
#pragma once
#include <bit>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <glm/glm.hpp>

#define OUT(T) T&
#define INOUT(T) T&
#define KERNEL [[gnu::always_inline]] inline

namespace hoifit::kernels {

namespace detail {
using glm::clamp;
using glm::dot;
using glm::ivec2;
using glm::ivec4;
using glm::max;
using glm::min;
using std::abs;
using std::ceil;
using std::floor;
using std::sqrt;
using uint = uint32_t;

// exp for the float kernels: branch-free, so that the pixel loops vectorise (std::exp is a
// library call). exp(x) = 2^n * e^r with n = round(x / ln 2), r = x - n ln 2 (ln 2 split in
// two for an exact product) and e^r by its degree-6 Taylor polynomial on |r| <= ln(2)/2.
// Relative error below 2e-7 on [-87, 88] (tested in test_kernels.cpp); 0 below -87 (where
// float would be denormal: the renderer's products treat both the same), inf above 88.
[[gnu::always_inline]] inline float exp(float x) {
  const float n = std::nearbyint(x * 1.44269504f);
  const float r = (x - n * 0.693145752f) - n * 1.42860677e-6f;
  float p = 1.0f / 720.0f;
  p = p * r + 1.0f / 120.0f;
  p = p * r + 1.0f / 24.0f;
  p = p * r + 1.0f / 6.0f;
  p = p * r + 0.5f;
  p = p * r + 1.0f;
  p = p * r + 1.0f;
  const int32_t e = int32_t(std::clamp(n, -127.0f, 128.0f)) + 127;
  const float scale = std::bit_cast<float>(uint32_t(std::clamp(e, 0, 255)) << 23);
  return x < -87.0f ? 0.0f : (x > 88.0f ? INFINITY : p * scale);
}
inline double exp(double x) { return std::exp(x); }
}  // namespace detail

namespace abi {
using namespace detail;
using real = float;
using real2 = glm::vec2;
using real3 = glm::vec3;
using real4 = glm::vec4;
#include "kernels/raster_types.glsl"
}  // namespace abi

// Not every translation unit uses every kernel.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
namespace f {
namespace {  // internal linkage: every translation unit inlines its own copy
using namespace detail;
using real = float;
using real2 = glm::vec2;
using real3 = glm::vec3;
using real4 = glm::vec4;
#include "kernels/raster_math.glsl"
}  // namespace
}  // namespace f

namespace d {
namespace {  // internal linkage: every translation unit inlines its own copy
using namespace detail;
using real = double;
using real2 = glm::dvec2;
using real3 = glm::dvec3;
using real4 = glm::dvec4;
#include "kernels/raster_math.glsl"
}  // namespace
}  // namespace d
#pragma GCC diagnostic pop

// The std430 layouts of kernels/raster_types.glsl.
static_assert(sizeof(abi::RasterParams) == 56);
static_assert(offsetof(abi::RasterParams, sigma) == 28);
static_assert(offsetof(abi::RasterParams, flags) == 52);
static_assert(sizeof(abi::ItemDesc) == 32 && offsetof(abi::ItemDesc, K) == 16);
static_assert(sizeof(abi::ModelDesc) == 16);
static_assert(sizeof(abi::FaceData) == 40 && offsetof(abi::FaceData, rect_min) == 24 &&
              offsetof(abi::FaceData, rect_max) == 32);

}  // namespace hoifit::kernels

#undef OUT
#undef INOUT
#undef KERNEL
