// `hoifit synth`: writes a synthetic benchmark in the D3D-HOI layout (synth.hpp).
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "app/stop.hpp"
#include "hoifit/error.hpp"
#include "hoifit/synth.hpp"
#include "hoifit/synth_cad.hpp"

namespace hoifit::app {

namespace {
const char* kHelp = R"(usage: hoifit synth --out DIR [--preset clean|d3d] [--categories LIST|all]
                    [--videos N] [--frames N] [--seed S] [--threads N] [--replace]
Writes DIR/videos/<category>/<video>/ (the D3D-HOI layout: 3d_info.txt, jointstate.txt,
frames/, gt_mask/, smplv2d/, smplmesh/, joints3d/, body.json), DIR/cad/<category>/<id>/
(every procedural model of the categories used, under numeric ids) and DIR/synth.json (the
options that decide the videos' content: preset, seed, frames, version). Into a DIR made
with the same ones it adds or rewrites videos (other categories, more videos); into one
made with others it refuses, since its videos would mix with these.
  --preset      clean: no noise, person 175 cm; d3d (default): noisy like estimated inputs
  --categories  comma-separated category names, or all (default)
  --videos      videos per category (default 1)
  --frames      frames per video (default: random in 20..40)
  --seed        random seed (default 1); the same seed gives the same bytes
  --threads     host threads that render the masks and frames (default: all)
  --replace     remove DIR/videos and DIR/cad first when DIR/synth.json records other options
)";
}  // namespace

int cmd_synth(const std::vector<std::string>& argv) {
  Args args(argv, {"out", "preset", "categories", "videos", "frames", "seed", "threads"},
            {"help", "replace"});
  if (args.has("help")) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  const std::filesystem::path out = args.required("out");
  SynthOptions options;
  options.preset =
      args.choice("preset", {"d3d", "clean"}) == 1 ? SynthPreset::Clean : SynthPreset::D3d;
  options.categories = args.categories("categories", "all");
  options.videos = uint32_t(args.integer("videos", 1, 1, 10000));
  options.frames = uint32_t(args.integer("frames", 0, 4, 1000));
  if (!args.has("frames")) options.frames = 0;
  options.seed = uint64_t(args.integer("seed", 1, 0, 9007199254740991L));
  options.replace = args.has("replace");
  options.threads = unsigned(args.integer("threads", 0, 0, 1024));
  StopGuard guard;
  options.stop = stop_flag();
  std::size_t written = 0;
  try {
    written = write_synth_dataset(out, options);
  } catch (const Error& e) {
    if (e.kind() == ErrorKind::Interrupted)
      std::fprintf(stderr,
                   "hoifit synth: stopped: the videos written so far are whole, but the dataset "
                   "is not complete (run the same command again)\n");
    throw;
  }
  std::printf("wrote %zu videos to %s\n", written, (out / "videos").string().c_str());
  return 0;
}

}  // namespace hoifit::app
