// kernels/pose_shader_common.glsl: declarations shared by the posed path's shaders (GLSL
// only): the kernel files they use and their push constants (PoseParams).
#ifndef HOIFIT_POSE_SHADER_COMMON_GLSL
#define HOIFIT_POSE_SHADER_COMMON_GLSL
#include "prelude.glsl"
#include "raster_types.glsl"
#include "pose_types.glsl"
#include "pose_math.glsl"

layout(push_constant) uniform Push { PoseParams PP; };
#endif
