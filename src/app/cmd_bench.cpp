// `hoifit bench raster`: renderer throughput (energy + vertex gradients, as the optimiser
// uses it) on the testbed workload, per backend and batch size.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/raster_testbed.hpp"

namespace hoifit::app {

namespace {

const char* kHelp = R"(usage: hoifit bench raster [--backend cpu|vulkan|both] [--batches 1,8,64,512]
                          [--min-seconds 1] [--device N] [--json FILE]
Forward + backward (energies and vertex gradients) of a closed 2520-triangle mesh covering
about 35% of a 256x256 mask, B items per call. Prints frame evaluations per second and
pixel-face pairs per second (pairs within the faces' blur-expanded boxes, counted forward;
the JSON also gives how many of them lie within the blur radius).
)";

std::string cpu_name() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

struct Measure {
  double seconds = 0;
  uint32_t calls = 0;
};

Measure time_calls(Rasterizer& r, const RasterTestbed& tb, const RasterOptions& o, double min_s) {
  r.render(tb.items, tb.vertices, o);  // warm-up: pipelines, buffers, bin capacity
  Measure m;
  const auto start = std::chrono::steady_clock::now();
  do {
    r.render(tb.items, tb.vertices, o);
    ++m.calls;
    m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  } while (m.seconds < min_s);
  return m;
}

int bench_raster(const Args& args) {
  const std::string backend = args.str("backend", "both");
  if (backend != "cpu" && backend != "vulkan" && backend != "both")
    throw bad_input("--backend must be cpu, vulkan or both");
  const std::vector<long> batches = args.integer_list("batches", {1, 8, 64, 512}, 1, 65536);
  const double min_s = args.number("min-seconds", 1.0, 0.0, 3600.0);
  const int device = int(args.integer("device", -1, -1, 1 << 20));

  std::vector<std::pair<std::string, std::unique_ptr<Rasterizer>>> backends;
  if (backend != "vulkan") backends.emplace_back("cpu", make_cpu_rasterizer());
  if (backend != "cpu") backends.emplace_back("vulkan", make_vulkan_rasterizer(device));

  std::string device_desc = cpu_name() + " (" + std::to_string(std::thread::hardware_concurrency()) +
                            " threads)";
  for (auto& [name, r] : backends)
    if (name == "vulkan") device_desc += "; " + r->name();
  std::printf("device: %s\n", device_desc.c_str());
  std::printf("%-8s %6s %10s %14s %12s %12s\n", "backend", "batch", "calls", "frame-evals/s",
              "G pairs/s", "pairs/frame");
  nlohmann::json results = nlohmann::json::array();
  RasterOptions o;  // mask loss, gradients, no silhouette read-back
  auto counter = make_cpu_rasterizer();
  for (long B : batches) {
    const RasterTestbed tb = make_raster_testbed(uint32_t(B), 7);
    // Pairs are a property of the workload (same faces, boxes and tiles on both backends);
    // the CPU backend counts them.
    counter->set_scene(tb.scene);
    const RasterResult counted = counter->render(tb.items, tb.vertices, o);
    const uint64_t pairs = counted.pairs;
    for (auto& [name, r] : backends) {
      r->set_scene(tb.scene);
      const Measure m = time_calls(*r, tb, o, min_s);
      const double evals = double(B) * m.calls / m.seconds;
      const double pps = double(pairs) * m.calls / m.seconds;
      std::printf("%-8s %6ld %10u %14.1f %12.3f %12.0f\n", name.c_str(), B, m.calls, evals,
                  pps * 1e-9, double(pairs) / double(B));
      std::fflush(stdout);
      results.push_back({{"backend", name},
                         {"batch", B},
                         {"calls", m.calls},
                         {"seconds", m.seconds},
                         {"frame_evals_per_s", evals},
                         {"pairs_per_s", pps},
                         {"pairs_per_frame", double(pairs) / double(B)},
                         {"pairs_within_radius_per_frame", double(counted.pairs_within) / double(B)}});
    }
  }
  if (args.has("json"))
    write_json_atomic(args.str("json", ""), nlohmann::json{{"device", device_desc}, {"results", results}});
  return 0;
}

}  // namespace

int cmd_bench(const std::vector<std::string>& argv) {
  Args args(argv, {"backend", "batches", "min-seconds", "device", "json"}, {"help"});
  const auto& what = args.positional();
  if (args.has("help") || what.empty()) {
    std::fputs(kHelp, what.empty() && !args.has("help") ? stderr : stdout);
    return args.has("help") ? 0 : 2;
  }
  if (what.size() != 1 || what[0] != "raster")
    throw bad_input("unknown benchmark '" + what[0] + "' (available: raster)");
  return bench_raster(args);
}

}  // namespace hoifit::app
