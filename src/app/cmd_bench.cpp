// `hoifit bench raster`: renderer throughput (energy + vertex gradients, as the optimiser
// uses it) on the testbed workload, per backend and batch size.
// `hoifit bench search`: the whole combination search (fit_video) of one synthetic video,
// per backend and number of combinations.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/cad.hpp"
#include "hoifit/config.hpp"
#include "hoifit/raster_testbed.hpp"
#include "hoifit/search.hpp"
#include "hoifit/synth.hpp"
#include "hoifit/synth_cad.hpp"
#include "hoifit/video.hpp"

namespace hoifit::app {

namespace {

const char* kHelp = R"(usage: hoifit bench raster|search [options]
  raster   renderer throughput (one call: energies and vertex gradients of B frames)
  search   the whole search of one synthetic video (fit_video), N combinations
Run `hoifit bench raster --help` or `hoifit bench search --help` for the options.
)";

const std::vector<std::string> kBenchBackends = {"both", "cpu", "vulkan"};

const char* kRasterHelp =
    R"(usage: hoifit bench raster [--backend cpu|vulkan|both] [--batches 1,8,64,512]
                          [--min-seconds 1] [--device N] [--json FILE]
Forward + backward (energies and vertex gradients) of a closed 2520-triangle mesh covering
about 35% of a 256x256 mask, B items per call. Prints frame evaluations per second and
pixel-face pairs per second (pairs within the faces' blur-expanded boxes, counted forward;
the JSON also gives how many of them lie within the blur radius). --backend defaults to
both.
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
  const std::string backend = kBenchBackends[args.choice("backend", kBenchBackends)];
  const std::vector<long> batches = args.integer_list("batches", {1, 8, 64, 512}, 1, 65536);
  const double min_s = args.number("min-seconds", 1.0, 0.0, 3600.0);
  const int device = int(args.integer("device", -1, -1, 1 << 20));

  std::vector<std::pair<std::string, std::unique_ptr<Rasterizer>>> backends;
  if (backend != "vulkan") backends.emplace_back("cpu", make_cpu_rasterizer());
  if (backend != "cpu") backends.emplace_back("vulkan", make_vulkan_rasterizer(device));

  std::string device_desc =
      cpu_name() + " (" + std::to_string(std::thread::hardware_concurrency()) + " threads)";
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
      results.push_back(
          {{"backend", name},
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
    write_json_atomic(args.str("json", ""),
                      nlohmann::json{{"device", device_desc}, {"results", results}});
  return 0;
}

const char* kSearchHelp =
    R"(usage: hoifit bench search [--backend cpu|vulkan|both] [--combos 1,8,32,128]
                          [--frames 25] [--mask-size 256] [--iters 200] [--category C]
                          [--threads N] [--device N] [--json FILE]
The whole search (`hoifit fit` without the file output: human fit, window, initialisation,
Adam over every combination x frame, final evaluation, ranking) of one synthetic video
(d3d preset, seed 1, 256x256 masks, CAD models of about 2500 triangles) generated in a
temporary folder and removed at the end. N combinations are the first N (model, part,
contact vertex) of the category's models for the video's hand, the video's own model first;
the models are repeated (under new ids) when N exceeds what the category has
(storage_prismatic, the default: 36 per hand). Before the measurements each backend runs
the search once with 1 combination and 1 iteration (pipelines, buffers).
Prints per backend and N the seconds per video and combination-frame-iterations per
second (N x frames x iterations / seconds), and the ratio vulkan / cpu when both run.
  --backend B       cpu, vulkan or both (default both)
  --combos LIST     numbers of combinations (default 1,8,32,128)
  --category C      the video's category (default storage_prismatic, the most combinations)
  --frames N        frames of the video (default 25, at least 3)
  --mask-size N     mask term resolution, a divisor of 256 (default 256)
  --iters N         Adam iterations (default 200)
  --threads N       host threads (default: all)
  --device N        Vulkan device index (see `hoifit devices`)
  --json FILE       {"device", "video", "results": [{"backend", "combinations", "frames",
                    "iterations", "seconds", "combo_frame_iters_per_s", ...}], "ratio..."}
)";

// A temporary folder, removed (with everything in it) when this goes out of scope.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& stem)
      : path(std::filesystem::temp_directory_path() / (stem + "-" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

// The first `n` (model, part, contact vertex) of `models` (in this order, repeated under the
// ids "<id>-r2", "<id>-r3", ... when n exceeds them): copies whose parts keep only the
// contacts taken. With one hand, fit_video enumerates exactly these n combinations.
std::vector<std::shared_ptr<const ArticulatedModel>> first_combinations(
    const std::vector<ArticulatedModel>& models, uint32_t n) {
  std::vector<std::shared_ptr<const ArticulatedModel>> out;
  uint32_t taken = 0;
  for (uint32_t repeat = 1; taken < n; ++repeat) {
    const uint32_t before = taken;
    for (const ArticulatedModel& model : models) {
      if (taken == n) break;
      ArticulatedModel copy = model;
      if (repeat > 1) copy.id += "-r" + std::to_string(repeat);
      uint32_t kept = 0;
      for (std::size_t p = 0; p < copy.parts.size(); ++p) {
        auto& contacts = copy.parts[p].contacts;
        if (p >= copy.movable_count()) continue;  // the base: not searched
        const uint32_t take = std::min<uint32_t>(uint32_t(contacts.size()), n - taken);
        contacts.resize(take);
        taken += take;
        kept += take;
      }
      if (kept > 0) out.push_back(std::make_shared<const ArticulatedModel>(std::move(copy)));
    }
    if (taken == before) throw bad_input("the category's models have no contact vertex");
  }
  return out;
}

int bench_search(const Args& args) {
  const std::string backend = kBenchBackends[args.choice("backend", kBenchBackends)];
  const std::vector<long> combos = args.integer_list("combos", {1, 8, 32, 128}, 1, 100000);
  const uint32_t frames = uint32_t(args.integer("frames", 25, 3, 1000));
  const uint32_t mask_size = uint32_t(args.integer("mask-size", kSynthMaskSize, 1, kSynthMaskSize));
  if (kSynthMaskSize % mask_size != 0)
    throw bad_input("--mask-size must divide " + std::to_string(kSynthMaskSize) + ", not " +
                    std::to_string(mask_size));
  const uint32_t iterations = uint32_t(args.integer("iters", 200, 1, 100000));
  const unsigned threads = unsigned(args.integer("threads", 0, 0, 1024));
  const int device = int(args.integer("device", -1, -1, 1 << 20));
  const std::string category = args.str("category", "storage_prismatic");
  if (!is_known_category(category))
    throw bad_input("--category: unknown category '" + category + "'");

  std::vector<std::pair<std::string, std::unique_ptr<Rasterizer>>> backends;
  if (backend != "vulkan") backends.emplace_back("cpu", make_cpu_rasterizer(threads));
  if (backend != "cpu") backends.emplace_back("vulkan", make_vulkan_rasterizer(device));
  const unsigned host_threads = threads ? threads : std::thread::hardware_concurrency();
  std::string device_desc = cpu_name() + " (" + std::to_string(host_threads) + " threads)";
  for (auto& [name, r] : backends)
    if (name == "vulkan") device_desc += "; " + r->name();

  // The video: written as `hoifit synth` would, read back as `hoifit fit` would.
  TempDir tmp("hoifit-bench-search");
  SynthOptions synth;
  synth.preset = SynthPreset::D3d;
  synth.categories = {category};
  synth.videos = 1;
  synth.frames = frames;
  synth.seed = 1;
  const SynthScene scene = make_synth_scene(make_category_models(category), category, 0, synth);
  write_synth_dataset(tmp.path, synth);
  const Video video = load_video(tmp.path / "videos" / category / scene.video_name);
  std::vector<ArticulatedModel> models = read_cad_models(tmp.path / "cad", category);
  const std::string truth = synth_cad_numeric_id(category, scene.model_index);
  std::stable_partition(models.begin(), models.end(),
                        [&](const ArticulatedModel& m) { return m.id == truth; });
  std::size_t triangles = 0;
  for (const ArticulatedModel& m : models) triangles += m.triangles.size();
  const double mean_triangles = double(triangles) / double(models.size());

  SearchOptions options;
  options.iterations = iterations;
  options.weights = default_config().for_category(category);
  options.hand = scene.hand;
  options.mask_size = mask_size;
  options.threads = threads;

  std::printf("device: %s\n", device_desc.c_str());
  std::printf("video: %s %s, %u frames, %ux%u masks, %u iterations, %zu models of %.0f triangles "
              "on average, %s hand\n",
              category.c_str(), video.name.c_str(), frames, mask_size, mask_size, iterations,
              models.size(), mean_triangles, hand_name(scene.hand));
  std::fflush(stdout);
  for (auto& [name, r] : backends) {  // warm-up
    SearchOptions warm = options;
    warm.iterations = 1;
    fit_video(video, first_combinations(models, 1), *r, warm);
  }
  std::printf("%-8s %7s %7s %6s %10s %18s %7s\n", "backend", "combos", "frames", "iters",
              "s/video", "combo-frame-it/s", "failed");
  nlohmann::json results = nlohmann::json::array();
  std::map<std::string, std::map<long, double>> rate;  // backend -> combinations -> rate
  for (long n : combos) {
    const auto subset = first_combinations(models, uint32_t(n));
    for (auto& [name, r] : backends) {
      SearchOptions o = options;
      const std::string label = name + ", " + std::to_string(n) + " combinations";
      o.progress = [label](const SearchProgress& p) {
        const uint32_t every = std::max<uint32_t>(1, p.iterations / 4);
        if (p.iterations >= 20 && p.iteration % every == 0 && p.iteration != p.iterations)
          std::fprintf(stderr, "bench search: %s: iteration %u/%u, %.1f s\n", label.c_str(),
                       p.iteration, p.iterations, p.seconds);
      };
      const auto start = std::chrono::steady_clock::now();
      const FitResult fit = fit_video(video, subset, *r, o);
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (fit.combination_count != uint32_t(n))
        throw internal_error("bench search: " + std::to_string(fit.combination_count) +
                             " combinations searched, " + std::to_string(n) + " asked for");
      const std::size_t failed = std::size_t(std::count_if(
          fit.combinations.begin(), fit.combinations.end(),
          [](const CombinationResult& c) { return c.failed; }));
      const double work = double(n) * frames * iterations;
      rate[name][n] = work / seconds;
      std::printf("%-8s %7ld %7u %6u %10.2f %18.1f %7zu\n", name.c_str(), n, frames, iterations,
                  seconds, work / seconds, failed);
      std::fflush(stdout);
      results.push_back({{"backend", name},
                         {"combinations", n},
                         {"frames", frames},
                         {"iterations", iterations},
                         {"seconds", seconds},
                         {"combo_frame_iters_per_s", work / seconds},
                         {"failed_combinations", failed},
                         {"mask_size", mask_size},
                         {"peak_rss_mb", fit.peak_rss_mb}});
    }
  }
  nlohmann::json report{{"device", device_desc},
                        {"video",
                         {{"category", category},
                          {"name", video.name},
                          {"preset", "d3d"},
                          {"seed", 1},
                          {"frames", frames},
                          {"mask_size", mask_size},
                          {"models", models.size()},
                          {"mean_triangles", mean_triangles}}},
                        {"results", results}};
  if (rate.count("cpu") && rate.count("vulkan")) {
    nlohmann::json ratio = nlohmann::json::object();
    std::printf("vulkan / cpu:");
    for (long n : combos) {
      const double x = rate["vulkan"][n] / rate["cpu"][n];
      std::printf(" %ld: %.2f", n, x);
      ratio[std::to_string(n)] = x;
    }
    std::printf("\n");
    report["ratio_vulkan_over_cpu"] = ratio;
  }
  if (args.has("json")) write_json_atomic(args.str("json", ""), report);
  return 0;
}

}  // namespace

int cmd_bench(const std::vector<std::string>& argv) {
  // One parser for both benchmarks (options may come before the benchmark's name); an
  // option of the other benchmark is refused.
  const std::set<std::string> raster_options = {"backend", "batches", "min-seconds", "device",
                                                "json"};
  const std::set<std::string> search_options = {"backend", "combos",  "frames", "mask-size",
                                                "iters",   "threads", "device", "category",
                                                "json"};
  std::set<std::string> all = raster_options;
  all.insert(search_options.begin(), search_options.end());
  Args args(argv, all, {"help"});
  const auto& what = args.positional();
  if (what.empty()) {
    std::fputs(kHelp, args.has("help") ? stdout : stderr);
    return args.has("help") ? 0 : 2;
  }
  if (what.size() > 1) throw bad_input("give one benchmark, not " + std::to_string(what.size()));
  if (what[0] != "raster" && what[0] != "search")
    throw bad_input("unknown benchmark '" + what[0] + "' (available: raster, search)");
  const bool search = what[0] == "search";
  if (args.has("help")) {
    std::fputs(search ? kSearchHelp : kRasterHelp, stdout);
    return 0;
  }
  for (const std::string& option : all) {
    if (args.has(option) && !(search ? search_options : raster_options).count(option))
      throw bad_input("option --" + option + " is not an option of `hoifit bench " + what[0] + "`");
  }
  return search ? bench_search(args) : bench_raster(args);
}

}  // namespace hoifit::app
