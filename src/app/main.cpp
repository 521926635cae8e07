// hoifit: recovers how a person opens an articulated object (its rotation, position, size
// and per-frame part motion) from a monocular video, by fitting CAD models with a batched
// differentiable soft silhouette renderer on Vulkan (or the CPU).
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "app/commands.hpp"
#include "app/stop.hpp"
#include "hoifit/error.hpp"

namespace {

const char* kUsage = R"(usage: hoifit <command> [options]

commands:
  demo                         the main job on a small synthetic set: search, metrics, pictures
  devices                      list Vulkan devices and the one hoifit would use
  silhouette --mesh M.obj ...  render one mesh's soft silhouette (and dE/dV against a target)
  inspect VIDEO_DIR [--cad D]  what a D3D-HOI video folder holds, and every problem in it
  import-partnet SRC --category C --out CAD_ROOT
                               convert a raw PartNet-Mobility model to the processed layout
  synth --out DIR              write a synthetic benchmark in the D3D-HOI layout
  fit VIDEO --cad D --out O    fit one video: the batched search over every combination
  batch DATA --cad D --out O   fit every video of a dataset (--shard I/N, --resume)
  render RESULT_DIR --video V  pictures of a fit (--cad D --out O): overlays, plots, mp4
  eval OUT_DIR --data DATA     the paper's metrics of the results (--format md|csv|json)
  bench raster                 renderer throughput, CPU and Vulkan
  bench search                 the whole search's throughput, CPU and Vulkan

Run `hoifit <command> --help` for its options.
)";

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    std::fputs(kUsage, args.empty() ? stderr : stdout);
    return args.empty() ? 2 : 0;
  }
  const std::string command = args[0];
  args.erase(args.begin());
  try {
    if (command == "devices") return hoifit::app::cmd_devices(args);
    if (command == "silhouette") return hoifit::app::cmd_silhouette(args);
    if (command == "bench") return hoifit::app::cmd_bench(args);
    if (command == "inspect") return hoifit::app::cmd_inspect(args);
    if (command == "import-partnet") return hoifit::app::cmd_import_partnet(args);
    if (command == "synth") return hoifit::app::cmd_synth(args);
    if (command == "fit") return hoifit::app::cmd_fit(args);
    if (command == "batch") return hoifit::app::cmd_batch(args);
    if (command == "demo") return hoifit::app::cmd_demo(args);
    if (command == "render") return hoifit::app::cmd_render(args);
    if (command == "eval") return hoifit::app::cmd_eval(args);
    if (command == "--version") {
      std::puts("hoifit 0.1.0");
      return 0;
    }
    std::fprintf(stderr, "hoifit: unknown command '%s'\n%s", command.c_str(), kUsage);
    return 2;
  } catch (const hoifit::Error& e) {
    if (e.kind() == hoifit::ErrorKind::Interrupted) {
      const int status = hoifit::app::report_interrupted(command);
      hoifit::app::end_by_stop_signal();  // as the signal would have, for the shell
      return status;
    }
    std::fprintf(stderr, "hoifit %s: %s\n", command.c_str(), e.what());
    return e.exit_status();
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "hoifit %s: out of memory\n", command.c_str());
    return 4;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hoifit %s: internal error: %s\n", command.c_str(), e.what());
    return 1;
  }
}
