// `hoifit render RESULT_DIR --video VIDEO_DIR --cad CAD_ROOT --out DIR`: the pictures of a
// fit (render.hpp).
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "app/stop.hpp"
#include "hoifit/error.hpp"
#include "hoifit/render.hpp"

namespace hoifit::app {

namespace {
const char* kHelp = R"(usage: hoifit render RESULT_DIR --video VIDEO_DIR --cad CAD_ROOT --out DIR
                     [--fps F] [--no-video] [--no-annotate] [--thumbnail-width N]
Draws a fit: RESULT_DIR is OUT_DIR/<video> of `hoifit fit` (or its result.json), VIDEO_DIR
the D3D-HOI video folder it was fitted to, CAD_ROOT the CAD library holding the chosen model.
Writes into DIR:
  frame_NNNN.png     each frame with the fitted object (moving part orange), the target
                     mask's outline, the palm and the contact vertex
  contact_sheet.png  all frames, downscaled, in a grid
  top_view.png       object and person seen from above (x-z plane, cm)
  motion.png         part motion per frame against jointstate.txt when present
  energy.png         selection energy per iteration
  video.mp4          the frames as a video, when ffmpeg is on PATH (else a notice)
  --fps              frames per second of video.mp4 (default 3, the D3D-HOI rate)
  --no-video         no video.mp4
  --no-annotate      frames without captions and legend
  --thumbnail-width  contact sheet thumbnails at most N pixels wide (default 320)
)";
}  // namespace

int cmd_render(const std::vector<std::string>& argv) {
  Args args(argv, {"video", "cad", "out", "fps", "thumbnail-width"},
            {"help", "no-video", "no-annotate"});
  if (args.has("help")) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  if (args.positional().size() != 1)
    throw bad_input("expected one RESULT_DIR, got " + std::to_string(args.positional().size()) +
                    " (see hoifit render --help)");
  const std::filesystem::path video = args.required("video"), cad = args.required("cad"),
                              out = args.required("out");
  RenderOptions options;
  options.fps = args.number("fps", 3.0, 0.1, 120.0);
  options.video = !args.has("no-video");
  options.annotate = !args.has("no-annotate");
  options.thumbnail_width = int(args.integer("thumbnail-width", 320, 16, 4096));
  const RenderInputs inputs = load_render_inputs(args.positional()[0], video, cad);
  StopGuard guard;
  options.stop = stop_flag();
  const RenderSummary summary = render_result(inputs, out, options);
  if (!summary.notice.empty())
    std::fprintf(stderr, "hoifit render: note: %s\n", summary.notice.c_str());
  std::printf("wrote %u frames, contact_sheet.png, top_view.png, motion.png, energy.png%s to %s\n",
              inputs.result.frames, summary.mp4 ? " and video.mp4" : "", out.string().c_str());
  return 0;
}

}  // namespace hoifit::app
