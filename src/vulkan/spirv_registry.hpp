// The SPIR-V of every shaders/*.comp, compiled and embedded at build time (see
// CMakeLists.txt); nothing is read or compiled at run time.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

namespace hoifit::vk {

struct EmbeddedShader {
  const char* name;  // file name without .comp
  const uint32_t* words;
  size_t word_count;
};

const std::vector<EmbeddedShader>& embedded_shaders();

// Throws hoifit::Error (Internal) when no shader of that name was embedded.
const EmbeddedShader& find_shader(std::string_view name);

}  // namespace hoifit::vk
