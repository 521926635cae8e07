// kernels/prelude.glsl: the GLSL side of the GLSL/C++ common subset.
//
// Files in kernels/ are written once and compiled twice: into the shaders (this prelude)
// and into the CPU backend (src/cpu/kernels.hpp, which includes them inside a namespace
// where `real` is float or double and the vector types are GLM's). Rules for kernel code:
//   - scalar/vector types: real, real2, real3, real4, int, uint, ivec2, ivec4, bool;
//   - literals through constructors: real(0.5), never a bare 0.5 (double in C++);
//   - output parameters: OUT(T) name, INOUT(T) name;
//   - PRECISE before a declaration keeps the GLSL compiler from reassociating or fusing
//     the operations that compute it (GLSL's `precise`; nothing in C++, which does not
//     reassociate without -ffast-math, but GCC does fuse a*b+c into one FMA where the
//     target has it unless -ffp-contract=off, which only the posing's file sets: so the
//     CPU backend's kernels agree with the shaders to rounding, not bit for bit, and its
//     own results are bit-identical within one binary);
//   - every function is declared KERNEL (nothing in GLSL; forced inlining in C++, so that
//     the CPU backend's pixel loops vectorise);
//   - only functions both sides have: dot, min, max, clamp, abs, exp, sqrt, floor, ceil.
#ifndef HOIFIT_PRELUDE_GLSL
#define HOIFIT_PRELUDE_GLSL
#define real float
#define real2 vec2
#define real3 vec3
#define real4 vec4
#define OUT(T) out T
#define INOUT(T) inout T
#define KERNEL
#define PRECISE precise
#endif
