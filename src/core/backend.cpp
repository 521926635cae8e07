#include "hoifit/backend.hpp"

#include <cstdio>
#include <cstdlib>

#include "hoifit/error.hpp"
#include "vulkan/context.hpp"

namespace hoifit {

std::unique_ptr<Rasterizer> make_rasterizer(const std::string& backend, int device) {
  if (backend == "cpu") return make_cpu_rasterizer();
  if (backend == "vulkan") return make_vulkan_rasterizer(device);
  if (backend == "auto") {
    try {
      // Unless a device was asked for, a CPU implementation of Vulkan (lavapipe) is passed
      // over: the CPU path computes the same thing ~8x faster on the same cores (README's
      // throughput table: 932 against 121 frame evaluations per second).
      const bool asked = device >= 0 || std::getenv("HOIFIT_DEVICE") != nullptr;
      if (!asked) {
        for (const vk::DeviceInfo& d : vk::list_devices(-1)) {
          if (d.chosen && d.type == "cpu") {
            std::fprintf(stderr,
                         "hoifit: the only Vulkan device is a CPU implementation (%s); using the "
                         "CPU backend, faster there (--backend vulkan or --device N uses it)\n",
                         d.name.c_str());
            return make_cpu_rasterizer();
          }
        }
      }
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
