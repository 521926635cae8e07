// The hoifit subcommands (src/app/*.cpp); each returns the process exit status.
#pragma once
#include <string>
#include <vector>

namespace hoifit::app {

int cmd_devices(const std::vector<std::string>& args);
int cmd_silhouette(const std::vector<std::string>& args);
int cmd_bench(const std::vector<std::string>& args);

}  // namespace hoifit::app
