// `hoifit fit` and `hoifit batch`: the combination search of one video or of a dataset.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "app/stop.hpp"
#include "hoifit/backend.hpp"
#include "hoifit/cad.hpp"
#include "hoifit/config.hpp"
#include "hoifit/error.hpp"
#include "hoifit/eval.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/render.hpp"
#include "hoifit/result.hpp"
#include "hoifit/search.hpp"
#include "hoifit/synth.hpp"
#include "hoifit/video.hpp"

namespace hoifit::app {

namespace {

const char* kFitHelp = R"(usage: hoifit fit VIDEO_DIR --cad CAD_ROOT --out OUT_DIR [options]
Searches every combination (CAD model x movable part x hand x contact vertex) of the video's
category in one batched workload and writes OUT_DIR/<video>/result.json (schema in
include/hoifit/result.hpp).
  --cad ROOT        processed CAD models: ROOT/<category>/<id>/motion.json + final/*.obj
  --category C      the video's category (default: from the folder or the video name)
  --model ID        only this CAD model      --part K   only this movable part
  --hand left|right only this hand
  --backend B       auto (default: Vulkan when a device exists, else CPU), vulkan or cpu
  --device N        Vulkan device index (see `hoifit devices`)
  --iters N         Adam iterations (default 200; lr 0.05, x0.1 after 75 %)
  --lr X            Adam learning rate (default 0.05)
  --config F        weights config (JSON; `--print-config` prints the defaults)
  --weights LIST    override weights: name=value,name=value (names: see --print-config)
  --window W        auto (default: inferred from masks and palms) or gt (jointstate.txt)
  --init I          auto (default: pose from the person and the masks, the part's motion
                    following the palm), reference (the reference's: identity, 250 cm,
                    motion 0), or gt (a diagnostic: the true model and part start at the
                    ground truth)
  --selection S     how combinations are ranked: model-by-mask (default: the model whose
                    combinations reach the lowest mask term, then within it the reference's
                    selection energy without its size prior), no-size (that energy over all
                    combinations) or reference (the reference's selection energy, whose size
                    prior favours whichever model was fitted smaller)
  --motion M        reference (default: free per-frame values) or steps (outside the
                    interaction window the part motion is optimised as steps from the
                    window's ends: the part holds where the hand left it unless the mask
                    says otherwise; measured mixed, see issue 5's note)
  --ground G        reference (default: the ground normal from the toes and ankles,
                    which leans back ~15 deg) or heels (toes and heels, on the floor;
                    measured mixed, see issue 5's note)
  --depth D         contact (default: palm depth vs the contact vertex's) or reference (body
                    root vs object origin, the reference's; biased towards the camera)
  --focal PX        focal length when the video has no 3d_info.txt
  --threads N       host threads (default: all)
  --mask-size N     mask term resolution, a divisor of the video's mask size (default: the
                    video's, 256 for D3D-HOI); smaller is faster and coarser
  --sigma S         mask blur sigma (default 1e-4, NDC^2 units as PyTorch3D's, the reference's)
  --sigma-final P   the blur it anneals to, in squared mask pixels (default 0.05; 0: no
                    annealing, the reference's behaviour)
  --anneal B,E      anneal from fraction B to E of the iterations (default 0.5,0.75)
  --rescan F        at fraction F of the iterations (default 0.4; 0: off, the reference's
                    behaviour) render the part at 7 values over its range in every frame,
                    and give the frames the hand does not hold the values that minimise
                    their mask terms plus the smoothness (a Viterbi pass), kept where the
                    whole energy falls
  --quiet           no progress      --verbose  every combination's energy at the end
)";

const char* kBatchHelp = R"(usage: hoifit batch DATA_ROOT --cad CAD_ROOT --out OUT_DIR [options]
Fits every video DATA_ROOT/<category>/<video>/ (those of a shard) like `hoifit fit`, and
writes OUT_DIR/<video>/result.json for each. A failed video is reported and the others go
on; the exit status is then non-zero.
  --categories LIST comma-separated categories (default: all nine)
  --shard I/N       only the videos whose index (0-based, in sorted order) modulo N is I
  --resume          skip videos whose result.json exists and reads back as this video's,
                    whatever its settings (one fitted with other weights, iterations,
                    modes, mask size or --model/--part/--hand is named, and counted at
                    the end: use a new OUT_DIR for new settings)
  and every option of `hoifit fit` except --category.
)";

const char* kDemoHelp =
    R"(usage: hoifit demo [--out DIR] [--backend B] [--categories LIST] [options]
The main job on an embedded default: writes a small synthetic set (the d3d preset: noisy
2D body vertices, palms off the handle, mask noise), runs the full search over every
combination of each video's category, prints per video the chosen combination against the
truth and the paper's metrics table, and writes everything under DIR (default
./hoifit-demo): data/ (videos and CAD models), results/ (result.json per video) and
pictures/ (hoifit render's overlays, contact sheet, top view, plots).
  --categories LIST comma-separated (default refrigerator,laptop,storage_prismatic)
  --frames N        frames per video (default 10)
  --seed S          synthetic data seed (default 1)
  --iters N (default 100), --mask-size N (default 128), --backend, --device, --threads,
  --weights, --config, --quiet: as for `hoifit fit`
The defaults keep the demo within about 3 minutes on 2 CPU cores without a GPU; the
accuracy benchmark (scripts/bench-accuracy.sh) uses the full settings.
)";

enum class Verbosity { Quiet, Normal, Verbose };

struct Common {
  std::filesystem::path cad, out;
  std::string backend = "auto";
  int device = -1;
  SearchOptions search;
  FitConfig config;
  std::string weight_overrides;
  Verbosity verbosity = Verbosity::Normal;
};

const std::vector<std::string> kBackends = {"auto", "vulkan", "cpu"};

const std::set<std::string> kCommonOptions = {
    "cad",   "out",     "model",     "part",   "hand",  "backend",     "device", "iters",
    "lr",    "config",  "weights",   "window", "init",  "selection",   "motion", "ground",
    "focal", "threads", "mask-size", "depth",  "sigma", "sigma-final", "anneal", "rescan"};

Common parse_common(const Args& args) {
  Common c;
  c.cad = args.required("cad");
  c.out = args.required("out");
  if (args.has("model")) c.search.model_id = args.str("model", "");
  if (args.has("part")) c.search.part = uint32_t(args.integer("part", 0, 0, 1000));
  if (args.has("hand")) {
    c.search.hand = args.choice("hand", {"left", "right"}) == 0 ? Hand::Left : Hand::Right;
  }
  c.backend = kBackends[args.choice("backend", kBackends)];
  c.device = int(args.integer("device", -1, -1, 64));
  c.search.iterations = uint32_t(args.integer("iters", 200, 1, 100000));
  c.search.lr = args.number("lr", 0.05, 1e-9, 10.0);
  c.config = args.has("config") ? read_config(args.str("config", "")) : default_config();
  c.weight_overrides = args.str("weights", "");
  {
    Weights check = c.config.weights;  // reject bad overrides before any work
    apply_weight_overrides(check, c.weight_overrides);
  }
  // The first value of each choice is the default.
  // The name tables are in enum order, their first name the default.
  c.search.window = WindowMode(args.choice("window", kWindowNames));
  c.search.init = InitMode(args.choice("init", kInitNames));
  c.search.selection = SelectionMode(args.choice("selection", kSelectionNames));
  c.search.motion_steps = args.choice("motion", kMotionNames) == 1;
  c.search.ground = GroundMode(args.choice("ground", kGroundNames));
  c.search.depth = DepthMode(args.choice("depth", kDepthNames));
  if (args.has("focal")) c.search.focal = args.number("focal", 1000, 1.0, 1e6);
  c.search.threads = unsigned(args.integer("threads", 0, 0, 1024));
  c.search.mask_size = uint32_t(args.integer("mask-size", 0, 0, 4096));
  c.search.sigma = args.number("sigma", c.search.sigma, 1e-12, 1.0);
  c.search.sigma_final_px2 = args.number("sigma-final", c.search.sigma_final_px2, 0.0, 1e6);
  c.search.rescan_at = args.number("rescan", c.search.rescan_at, 0.0, 1.0);
  if (args.has("anneal")) {
    const std::string a = args.str("anneal", "");
    const auto comma = a.find(',');
    try {
      if (comma == std::string::npos) throw std::invalid_argument(a);
      std::size_t n0 = 0, n1 = 0;
      c.search.anneal_begin = std::stod(a.substr(0, comma), &n0);
      c.search.anneal_end = std::stod(a.substr(comma + 1), &n1);
      if (n0 != comma || n1 != a.size() - comma - 1) throw std::invalid_argument(a);
    } catch (const std::exception&) {
      throw bad_input("--anneal must be BEGIN,END (fractions of the iterations), not '" + a + "'");
    }
    if (!(c.search.anneal_begin >= 0 && c.search.anneal_begin <= c.search.anneal_end &&
          c.search.anneal_end <= 1)) {
      throw bad_input("--anneal needs 0 <= BEGIN <= END <= 1, not '" + a + "'");
    }
  }
  if (args.has("quiet")) c.verbosity = Verbosity::Quiet;
  if (args.has("verbose")) c.verbosity = Verbosity::Verbose;
  return c;
}

std::string format_seconds(double s) {
  char text[32];
  if (s < 60)
    std::snprintf(text, sizeof text, "%.0fs", s);
  else
    std::snprintf(text, sizeof text, "%dm%02ds", int(s) / 60, int(s) % 60);
  return text;
}

// A progress reporter: a bar on a terminal, periodic plain lines otherwise.
std::function<void(const SearchProgress&)> make_progress(Verbosity verbosity,
                                                         const std::string& label) {
  if (verbosity == Verbosity::Quiet) return nullptr;
  const bool tty = isatty(fileno(stderr)) != 0;
  return [tty, label](const SearchProgress& p) {
    const double eta = p.iteration ? p.seconds / p.iteration * (p.iterations - p.iteration) : 0;
    if (tty) {
      const int width = 30;
      const int filled = int(double(width) * p.iteration / p.iterations);
      std::fprintf(stderr, "\r%s [%.*s%*s] %u/%u it, %u/%u combos, E %.5g, ETA %s   ",
                   label.c_str(), filled, "##############################", width - filled, "",
                   p.iteration, p.iterations, p.active, p.combinations, p.best_energy,
                   format_seconds(eta).c_str());
      if (p.iteration == p.iterations) std::fputc('\n', stderr);
    } else {
      const uint32_t every = std::max<uint32_t>(1, p.iterations / 10);
      if (p.iteration % every == 0 || p.iteration == p.iterations) {
        std::fprintf(stderr,
                     "%s: iteration %u/%u, %u/%u combinations, best energy %.6g, %s, ETA %s\n",
                     label.c_str(), p.iteration, p.iterations, p.active, p.combinations,
                     p.best_energy, format_seconds(p.seconds).c_str(), format_seconds(eta).c_str());
      }
    }
  };
}

// result.json is JSON, hence UTF-8, and records the video's folder name and the CAD model
// ids (folder names too): a name that is not UTF-8 (a Latin-1 name, say) is refused before
// the fit rather than failing to be written after it.
void require_utf8_name(const std::string& name, const std::filesystem::path& dir) {
  try {
    (void)nlohmann::json(name).dump();
  } catch (const nlohmann::json::exception&) {
    throw bad_input(dir.string() + ": folder name " + quote_excerpt(name) +
                    " is not valid UTF-8 (result.json records it); rename it");
  }
}

class ModelCache {
 public:
  explicit ModelCache(std::filesystem::path root) : root_(std::move(root)) {}
  const std::vector<std::shared_ptr<const ArticulatedModel>>& get(const std::string& category) {
    auto it = cache_.find(category);
    if (it != cache_.end()) return it->second;
    std::vector<std::shared_ptr<const ArticulatedModel>> models;
    for (ArticulatedModel& model : read_cad_models(root_, category)) {
      require_utf8_name(model.id, root_ / category / model.id);
      models.push_back(std::make_shared<const ArticulatedModel>(std::move(model)));
    }
    return cache_[category] = std::move(models);
  }

 private:
  std::filesystem::path root_;
  std::map<std::string, std::vector<std::shared_ptr<const ArticulatedModel>>> cache_;
};

// The search options of a video of `category`: the common ones with the category's
// weights and the --weights overrides.
SearchOptions search_options(const Common& common, const std::string& category) {
  SearchOptions options = common.search;
  options.weights = common.config.for_category(category);
  apply_weight_overrides(options.weights, common.weight_overrides);
  return options;
}

// How a finished result's settings differ from those this run would give the video
// (options_settings_json's keys): "" when alike, else up to three as "iterations 100, now
// 200", "weights.facing 0.5, now 0.25" ("absent" where the result lacks the key).
std::string settings_difference(const std::string& result_settings,
                                const std::string& current_settings) {
  const auto result = flat_settings(result_settings);
  const auto current = flat_settings(current_settings);
  if (!current) throw internal_error("the search's settings are not a JSON object");
  const std::map<std::string, std::string> none;
  const std::map<std::string, std::string>& before = result ? *result : none;
  std::vector<std::string> differences;
  for (const auto& [key, now] : *current) {
    const auto was = before.find(key);
    if (was != before.end() && was->second == now) continue;
    differences.push_back(key + " " + (was == before.end() ? std::string("absent") : was->second) +
                          ", now " + now);
  }
  std::string text;
  for (std::size_t i = 0; i < differences.size() && i < 3; ++i)
    text += (i > 0 ? "; " : "") + differences[i];
  if (differences.size() > 3) text += "; " + std::to_string(differences.size() - 3) + " more";
  return text;
}

// With --verbose, one line on stderr: the backend and the host threads it runs on.
void describe_backend(const char* command, const Common& common, const Rasterizer& rasterizer) {
  if (common.verbosity != Verbosity::Verbose) return;
  const unsigned host = common.search.threads ? common.search.threads
                                              : std::max(1u, std::thread::hardware_concurrency());
  const std::string renderer =
      rasterizer.host_threads()
          ? ", " + std::to_string(rasterizer.host_threads()) + " for the renderer"
          : "";
  std::fprintf(stderr, "hoifit %s: backend %s; host threads: %u for the energy terms%s\n", command,
               rasterizer.name().c_str(), host, renderer.c_str());
}

// Fits one video and writes its result; returns the result.
FitResult fit_one(const std::filesystem::path& video_dir, const std::string& category_override,
                  const Common& common, ModelCache& cache, Rasterizer& rasterizer) {
  Video video = load_video(video_dir);
  require_utf8_name(video.name, video_dir);
  for (const auto& problem : video.problems) {
    if (common.verbosity != Verbosity::Quiet) {
      std::fprintf(stderr, "warning: %s\n", problem.message.c_str());
    }
  }
  if (!category_override.empty()) {
    if (!is_known_category(category_override)) {
      throw bad_input("--category: unknown category '" + category_override + "'");
    }
    video.category = category_override;
  }
  if (video.category.empty()) {
    throw bad_input(video_dir.string() +
                    ": unknown category (not a category folder, no known name prefix); give "
                    "--category");
  }
  // The output folder first: one that cannot be made (a file of that name, a read-only or
  // full disk) fails before the fit rather than after it. The folders it made are removed
  // again when the fit fails (nothing is left behind, as before).
  const std::filesystem::path out_dir = common.out / video.name;
  std::vector<std::filesystem::path> made;
  for (const std::filesystem::path& p : {common.out, out_dir}) {
    std::error_code ec;
    if (!std::filesystem::exists(p, ec)) made.push_back(p);
  }
  std::error_code dir_error;
  std::filesystem::create_directories(out_dir, dir_error);
  if (dir_error || !std::filesystem::is_directory(out_dir)) {
    throw bad_input(out_dir.string() + ": cannot create the output folder (" +
                    (dir_error ? dir_error.message() : std::string("not a directory")) + ")");
  }
  struct RemoveUnlessKept {
    std::vector<std::filesystem::path> paths;
    bool keep = false;
    ~RemoveUnlessKept() {
      if (keep) return;
      std::error_code ec;  // std::filesystem::remove removes only empty folders
      for (auto it = paths.rbegin(); it != paths.rend(); ++it) std::filesystem::remove(*it, ec);
    }
  } cleanup{made};
  SearchOptions options = search_options(common, video.category);
  options.progress = make_progress(common.verbosity, video.name);
  options.stop = stop_flag();
  FitResult result = fit_video(video, cache.get(video.category), rasterizer, options);
  const std::string name = rasterizer.name();
  result.backend = name.rfind("vulkan", 0) == 0 ? "vulkan" : "cpu";
  result.device = name;
  nlohmann::json settings = nlohmann::json::parse(result.settings_json);
  settings["backend"] = result.backend;
  settings["device"] = result.device;
  result.settings_json = settings.dump();
  write_result(out_dir / "result.json", result);
  cleanup.keep = true;
  if (common.verbosity != Verbosity::Quiet) {
    std::printf("%s: %s part %u, %s hand, contact %u, energy %.6g (%u combinations, %.1f s)\n",
                video.name.c_str(), result.cad_id.c_str(), result.part, hand_name(result.hand),
                result.contact_vertex, result.energy, result.combination_count, result.seconds);
    if (const auto margin = model_margin(result)) {
      std::printf("  the next model, %s, is %+.2f %% by the %s%s\n", margin->next_cad_id.c_str(),
                  100.0 * margin->relative(), margin->by.c_str(),
                  margin->close() ? ": a close call" : "");
    }
    if (common.verbosity == Verbosity::Verbose) {
      for (const CombinationResult& c : result.combinations) {
        if (c.failed) {
          std::printf("  %s part %u %s contact %u: FAILED (%s)\n", c.cad_id.c_str(), c.part,
                      hand_name(c.hand), c.contact_vertex, c.failure.c_str());
        } else {
          std::printf("  %s part %u %s contact %u: %.6g%s\n", c.cad_id.c_str(), c.part,
                      hand_name(c.hand), c.contact_vertex, *c.selection_energy,
                      c.rescanned ? " (motion rescanned)" : "");
        }
      }
    }
  }
  return result;
}

// fit_one, and with --backend auto a lost device or exhausted device memory switches to the
// CPU backend (for this and every later video) and fits the video again.
FitResult fit_with_fallback(const std::filesystem::path& video_dir, const std::string& category,
                            const Common& common, ModelCache& cache,
                            std::unique_ptr<Rasterizer>& rasterizer) {
  try {
    return fit_one(video_dir, category, common, cache, *rasterizer);
  } catch (const Error& e) {
    const bool device_fault =
        e.kind() == ErrorKind::DeviceLost || e.kind() == ErrorKind::OutOfMemory;
    if (!device_fault || common.backend != "auto" || rasterizer->name().rfind("vulkan", 0) != 0) {
      throw;
    }
    std::fprintf(stderr, "hoifit: %s; continuing on the CPU backend\n", e.what());
    rasterizer = make_cpu_rasterizer(common.search.threads);
    return fit_one(video_dir, category, common, cache, *rasterizer);
  }
}

}  // namespace

int cmd_fit(const std::vector<std::string>& argv) {
  std::set<std::string> options = kCommonOptions;
  options.insert("category");
  Args args(argv, options, {"help", "quiet", "verbose", "print-config"});
  if (args.has("help")) {
    std::fputs(kFitHelp, stdout);
    return 0;
  }
  if (args.has("print-config")) {
    const FitConfig config =
        args.has("config") ? read_config(args.str("config", "")) : default_config();
    std::printf("%s\n", config_json(config).c_str());
    return 0;
  }
  if (args.positional().size() != 1) throw bad_input("give exactly one VIDEO_DIR");
  Common common = parse_common(args);
  require_directory(args.positional()[0]);
  require_directory(common.cad);
  ModelCache cache(common.cad);
  std::unique_ptr<Rasterizer> rasterizer =
      make_rasterizer(common.backend, common.device, common.search.threads);
  describe_backend("fit", common, *rasterizer);
  StopGuard guard;
  fit_with_fallback(args.positional()[0], args.str("category", ""), common, cache, rasterizer);
  return 0;
}

int cmd_batch(const std::vector<std::string>& argv) {
  std::set<std::string> options = kCommonOptions;
  options.insert({"categories", "shard"});
  Args args(argv, options, {"help", "quiet", "verbose", "resume"});
  if (args.has("help")) {
    std::fputs(kBatchHelp, stdout);
    return 0;
  }
  if (args.positional().size() != 1) throw bad_input("give exactly one DATA_ROOT");
  const std::filesystem::path root = args.positional()[0];
  Common common = parse_common(args);
  require_directory(root);
  require_directory(common.cad);
  const std::vector<std::string> categories = args.categories("categories", "all");
  uint32_t shard = 0, shards = 1;
  if (args.has("shard")) {
    const std::string text = args.str("shard", "");
    unsigned i = 0, n = 0;
    char tail = 0;
    if (std::sscanf(text.c_str(), "%u/%u%c", &i, &n, &tail) != 2 || n == 0 || i >= n) {
      throw bad_input("--shard must be I/N with 0 <= I < N, not '" + text + "'");
    }
    shard = i, shards = n;
  }
  // Videos in sorted order: categories as listed, videos in natural order.
  std::vector<std::pair<std::string, std::filesystem::path>> videos;
  for (const std::string& category : categories) {
    const std::filesystem::path dir = root / category;
    if (!std::filesystem::is_directory(dir)) continue;
    for (const std::filesystem::path& video : list_directories(dir))
      videos.emplace_back(category, video);
  }
  if (videos.empty()) throw bad_input(root.string() + ": no video folders under <category>/");
  ModelCache cache(common.cad);
  std::unique_ptr<Rasterizer> rasterizer =
      make_rasterizer(common.backend, common.device, common.search.threads);
  describe_backend("batch", common, *rasterizer);
  StopGuard guard;
  std::vector<std::string> failures;
  std::size_t done = 0, skipped = 0, mine = 0, other_settings = 0;
  const std::size_t mine_total = (videos.size() + shards - 1 - shard) / shards;
  // Stopped by a signal: the finished results stay, and --resume goes on from there.
  auto stop_here = [&] {
    std::fprintf(stderr,
                 "hoifit batch: stopped with %zu of this shard's %zu videos done (%zu fitted by "
                 "this run, %zu failed); run it again with --resume to go on\n",
                 done + skipped, mine_total, done, failures.size());
    return interrupted_error();
  };
  for (std::size_t i = 0; i < videos.size(); ++i) {
    if (i % shards != shard) continue;
    if (stop_flag()->load()) throw stop_here();
    ++mine;
    const auto& [category, dir] = videos[i];
    const std::filesystem::path result_path = common.out / dir.filename() / "result.json";
    if (args.has("resume") && std::filesystem::exists(result_path)) {
      try {
        // A readable result of this video (not a copied or renamed folder's) is finished,
        // whatever its settings: a new OUT_DIR for new settings.
        const FitResult finished = read_result(result_path);
        if (finished.video == dir.filename().string()) {
          ++skipped;
          // Kept whatever its settings; a run with other settings says so (the first few).
          const std::string difference = settings_difference(
              finished.settings_json, options_settings_json(search_options(common, category)));
          if (!difference.empty() && ++other_settings <= 3)
            std::fprintf(stderr,
                         "hoifit batch: --resume keeps %s, fitted with other settings (%s); "
                         "give a new --out for new settings\n",
                         result_path.string().c_str(), difference.c_str());
          continue;
        }
      } catch (const Error&) {
        // unreadable: fit again
      }
    }
    try {
      fit_with_fallback(dir, category, common, cache, rasterizer);
      ++done;
    } catch (const Error& e) {
      if (e.kind() == ErrorKind::Interrupted) throw stop_here();
      failures.push_back(dir.string() + ": " + e.what());
      std::fprintf(stderr, "hoifit batch: %s: FAILED: %s\n", dir.string().c_str(), e.what());
    } catch (const std::bad_alloc&) {
      // One video too large for host memory: the others may fit.
      failures.push_back(dir.string() + ": out of host memory");
      std::fprintf(stderr, "hoifit batch: %s: FAILED: out of host memory\n", dir.string().c_str());
    } catch (const std::exception& e) {
      failures.push_back(dir.string() + ": " + e.what());
      std::fprintf(stderr, "hoifit batch: %s: FAILED: %s\n", dir.string().c_str(), e.what());
    }
  }
  const std::string kept =
      other_settings == 0 ? "" : " (" + std::to_string(other_settings) + " with other settings)";
  std::printf("batch: %zu videos in this shard, %zu fitted, %zu already done%s, %zu failed\n", mine,
              done, skipped, kept.c_str(), failures.size());
  for (const std::string& failure : failures) std::printf("  failed: %s\n", failure.c_str());
  return failures.empty() ? 0 : 1;
}

}  // namespace hoifit::app

namespace hoifit::app {

int cmd_demo(const std::vector<std::string>& argv) {
  Args args(argv,
            {"out", "backend", "device", "categories", "frames", "seed", "iters", "mask-size",
             "threads", "weights", "config"},
            {"help", "quiet"});
  if (args.has("help")) {
    std::fputs(kDemoHelp, stdout);
    return 0;
  }
  if (!args.positional().empty()) throw bad_input("demo takes no positional argument");
  const std::filesystem::path out = args.str("out", "hoifit-demo");
  Common common;
  common.out = out / "results";
  common.cad = out / "data" / "cad";
  common.backend = kBackends[args.choice("backend", kBackends)];
  common.device = int(args.integer("device", -1, -1, 64));
  common.search.iterations = uint32_t(args.integer("iters", 100, 1, 100000));
  common.search.mask_size = uint32_t(args.integer("mask-size", 128, 1, 4096));
  common.search.threads = unsigned(args.integer("threads", 0, 0, 1024));
  common.config = args.has("config") ? read_config(args.str("config", "")) : default_config();
  common.weight_overrides = args.str("weights", "");
  {
    Weights check = common.config.weights;
    apply_weight_overrides(check, common.weight_overrides);
  }
  if (args.has("quiet")) common.verbosity = Verbosity::Quiet;
  SynthOptions synth;
  synth.preset = SynthPreset::D3d;
  synth.videos = 1;
  synth.frames = uint32_t(args.integer("frames", 10, 4, 1000));
  synth.seed = uint64_t(args.integer("seed", 1, 0, 9007199254740991L));
  synth.categories = args.categories("categories", "refrigerator,laptop,storage_prismatic");
  synth.replace = true;  // the demo's own data: another --frames or --seed writes it anew
  synth.threads = common.search.threads;
  if (256 % common.search.mask_size != 0) {
    throw bad_input("--mask-size must divide the synthetic masks' 256");
  }

  const auto start = std::chrono::steady_clock::now();
  const std::filesystem::path data = out / "data";
  std::printf("hoifit demo: writing %zu synthetic videos (d3d preset, %u frames) to %s\n",
              synth.categories.size(), synth.frames, (data / "videos").string().c_str());
  StopGuard guard;
  synth.stop = stop_flag();
  write_synth_dataset(data, synth);
  ModelCache cache(common.cad);
  std::unique_ptr<Rasterizer> rasterizer =
      make_rasterizer(common.backend, common.device, common.search.threads);
  std::printf("hoifit demo: backend %s; %u iterations, masks %u px\n", rasterizer->name().c_str(),
              common.search.iterations, common.search.mask_size);
  std::vector<std::string> failures;
  // This run's videos only are fitted and evaluated (an earlier demo in the same folder
  // may have left other categories' videos and results).
  std::vector<VideoEvaluation> evaluated;
  for (const std::string& category : synth.categories) {
    for (const std::filesystem::path& video : list_directories(data / "videos" / category)) {
      // An earlier run's result of this video must not stand in for a failed fit.
      std::error_code ec;
      std::filesystem::remove(common.out / video.filename() / "result.json", ec);
      try {
        const FitResult r = fit_with_fallback(video, category, common, cache, rasterizer);
        const GroundTruth truth = read_ground_truth(video);
        const VideoMetrics m = evaluate_video(r, truth, category);
        std::printf("  truth: %s part %u | chosen %s part %u (%s) | orientation %.1f deg, location "
                    "%.1f cm, motion %.1f %s, dimensions %.1f cm\n",
                    truth.annotation.cad_model_id.c_str(), truth.annotation.part_id,
                    r.cad_id.c_str(), r.part, m.cad_correct ? "right model" : "WRONG model",
                    m.orientation_deg, m.location_cm, m.motion, r.motion_unit.c_str(),
                    m.dimension_cm);
        RenderOptions render;
        render.threads = common.search.threads;
        render.video = true;
        render.stop = stop_flag();
        const RenderInputs inputs =
            load_render_inputs(common.out / r.video / "result.json", video, common.cad);
        const RenderSummary pictures = render_result(inputs, out / "pictures" / r.video, render);
        if (!pictures.notice.empty() && common.verbosity != Verbosity::Quiet) {
          std::printf("  (%s)\n", pictures.notice.c_str());
        }
      } catch (const Error& e) {
        if (e.kind() == ErrorKind::Interrupted) throw;
        failures.push_back(video.string() + ": " + e.what());
        std::fprintf(stderr, "hoifit demo: %s: FAILED: %s\n", video.string().c_str(), e.what());
      }
      evaluated.push_back(evaluate_video_folder(common.out, video, category));
    }
  }
  Evaluation evaluation = summarise(std::move(evaluated));
  evaluation.out_dir = common.out;
  evaluation.data_root = data / "videos";
  std::printf("\n%s\n", format_markdown(evaluation, true).c_str());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("hoifit demo: done in %.0f s. Pictures: %s (per video: frame_NNNN.png, "
              "contact_sheet.png, top_view.png, motion.png, energy.png)\n",
              seconds, (out / "pictures").string().c_str());
  return failures.empty() ? 0 : 1;
}

}  // namespace hoifit::app
