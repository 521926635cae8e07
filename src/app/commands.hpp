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
int cmd_fit(const std::vector<std::string>& args);             // src/app/cmd_fit.cpp
int cmd_batch(const std::vector<std::string>& args);           // src/app/cmd_fit.cpp
int cmd_demo(const std::vector<std::string>& args);            // src/app/cmd_fit.cpp
int cmd_render(const std::vector<std::string>& args);          // src/app/cmd_render.cpp
int cmd_eval(const std::vector<std::string>& args);            // src/app/cmd_eval.cpp

}  // namespace hoifit::app
