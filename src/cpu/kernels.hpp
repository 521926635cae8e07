// The kernels/ math compiled as C++: the same source the shaders use (see
// kernels/prelude.glsl). kernels::f is the float instantiation (what the Vulkan shaders
// compute), kernels::d the double one (reference for gradient checks). The boundary structs
// of kernels/raster_types.glsl are compiled once, in float, with their layout checked.
#pragma once
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <glm/glm.hpp>

#define OUT(T) T&
#define INOUT(T) T&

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
using std::exp;
using std::floor;
using std::sqrt;
using uint = uint32_t;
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
static_assert(sizeof(abi::RasterParams) == 64);
static_assert(offsetof(abi::RasterParams, sigma) == 32);
static_assert(offsetof(abi::RasterParams, item_base) == 60);
static_assert(sizeof(abi::ItemDesc) == 32 && offsetof(abi::ItemDesc, K) == 16);
static_assert(sizeof(abi::ModelDesc) == 16);
static_assert(sizeof(abi::FaceData) == 40 && offsetof(abi::FaceData, rect_min) == 24 &&
              offsetof(abi::FaceData, rect_max) == 32);

}  // namespace hoifit::kernels

#undef OUT
#undef INOUT
