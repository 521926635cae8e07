#include <cstdio>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "vulkan/context.hpp"

namespace hoifit::app {

int cmd_devices(const std::vector<std::string>& argv) {
  Args args(argv, {"device"}, {"help"});
  if (args.has("help")) {
    std::puts("usage: hoifit devices [--device N]\n"
              "Lists the Vulkan devices; '*' marks the one hoifit uses (discrete > integrated >\n"
              "virtual > CPU, or --device N / HOIFIT_DEVICE=N).");
    return 0;
  }
  const int device = int(args.integer("device", -1, -1, 1 << 20));
  std::fputs(vk::format_devices(vk::list_devices(device)).c_str(), stdout);
  return 0;
}

}  // namespace hoifit::app
