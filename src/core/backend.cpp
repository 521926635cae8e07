#include "hoifit/backend.hpp"

#include <cstdio>

#include "hoifit/error.hpp"

namespace hoifit {

std::unique_ptr<Rasterizer> make_rasterizer(const std::string& backend, int device) {
  if (backend == "cpu") return make_cpu_rasterizer();
  if (backend == "vulkan") return make_vulkan_rasterizer(device);
  if (backend == "auto") {
    try {
      return make_vulkan_rasterizer(device);
    } catch (const Error& e) {
      if (e.kind() != ErrorKind::NoDevice) throw;
      std::fprintf(stderr, "hoifit: no Vulkan device (%s); using the CPU backend\n", e.what());
      return make_cpu_rasterizer();
    }
  }
  throw bad_input("--backend must be auto, vulkan or cpu, not '" + backend + "'");
}

}  // namespace hoifit
