// The hoifit subcommands (src/app/*.cpp); each returns the process exit status.
#pragma once
#include <string>
#include <vector>

namespace hoifit::app {

int cmd_devices(const std::vector<std::string>& args);
int cmd_silhouette(const std::vector<std::string>& args);
int cmd_bench(const std::vector<std::string>& args);
int cmd_inspect(const std::vector<std::string>& args);         // src/app/cmd_inspect.cpp
int cmd_import_partnet(const std::vector<std::string>& args);  // src/app/cmd_import_partnet.cpp
int cmd_synth(const std::vector<std::string>& args);           // src/app/cmd_synth.cpp

}  // namespace hoifit::app
