#include "hoifit/backend.hpp"

#include <cstdio>
#include <cstdlib>

#include "hoifit/error.hpp"
#include "vulkan/context.hpp"
#include "vulkan/raster_vk.hpp"

namespace hoifit {

std::unique_ptr<Rasterizer> make_rasterizer(const std::string& backend, int device,
                                            unsigned cpu_threads) {
  if (backend == "cpu") return make_cpu_rasterizer(cpu_threads);
  if (backend == "vulkan") return make_vulkan_rasterizer(device);
  if (backend == "auto") {
    try {
      // Unless a device was asked for, a CPU implementation of Vulkan (lavapipe) is passed
      // over: the CPU path computes the same thing ~8x faster on the same cores (README's
      // throughput table: 932 against 121 frame evaluations per second).
      const bool asked = device >= 0 || std::getenv("HOIFIT_DEVICE") != nullptr;
      vk::ContextOptions options;
      options.device = device;
      std::shared_ptr<vk::Context> context = vk::Context::create(options);
      // The ranking puts CPU implementations last: the chosen one is a CPU only when no
      // other device exists.
      if (!asked && context->info().type == "cpu") {
        std::fprintf(stderr,
                     "hoifit: the only Vulkan device is a CPU implementation (%s); using the "
                     "CPU backend, faster there (--backend vulkan or --device N uses it)\n",
                     context->info().name.c_str());
        return make_cpu_rasterizer(cpu_threads);
      }
      return make_vulkan_rasterizer(std::move(context));
    } catch (const Error& e) {
      if (e.kind() != ErrorKind::NoDevice) throw;
      std::fprintf(stderr, "hoifit: no Vulkan device (%s); using the CPU backend\n", e.what());
      return make_cpu_rasterizer(cpu_threads);
    }
  }
  throw bad_input("--backend must be auto, vulkan or cpu, not '" + backend + "'");
}

}  // namespace hoifit
