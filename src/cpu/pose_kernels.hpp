// kernels/pose_math.glsl and kernels/pose_types.glsl compiled as C++, alongside the
// renderer's kernels (src/cpu/kernels.hpp, whose conventions this follows):
// kernels::f::pose_point etc. in float (what the shaders compute), kernels::d:: in double
// (what the CPU backend's posed path uses), kernels::abi::PoseParams / PoseModelDesc with
// their std430 layout checked.
#pragma once
#include "cpu/kernels.hpp"

#define OUT(T) T&
#define INOUT(T) T&
#define KERNEL [[gnu::always_inline]] inline
#define PRECISE

namespace hoifit::kernels {

namespace abi {
#include "kernels/pose_types.glsl"
}  // namespace abi

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
namespace f {
namespace {
#include "kernels/pose_math.glsl"
}  // namespace
}  // namespace f

namespace d {
namespace {
#include "kernels/pose_math.glsl"
}  // namespace
}  // namespace d
#pragma GCC diagnostic pop

static_assert(sizeof(abi::PoseParams) == 32 && offsetof(abi::PoseParams, camera) == 16);
static_assert(sizeof(abi::PoseModelDesc) == 16);

}  // namespace hoifit::kernels

#undef OUT
#undef INOUT
#undef KERNEL
#undef PRECISE
