#version 450
// Test shader of tests/test_vulkan_context.cpp: dst[i] = src[i] * scale + offset, i < count.

layout(local_size_x = 64) in;

layout(set = 0, binding = 0) readonly buffer Src { float src[]; };
layout(set = 0, binding = 1) writeonly buffer Dst { float dst[]; };

layout(push_constant) uniform Push {
  float scale;
  float offset;
  uint count;
} pc;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i < pc.count) dst[i] = src[i] * pc.scale + pc.offset;
}
