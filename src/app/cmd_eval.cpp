// `hoifit eval OUT_DIR --data DATA_ROOT [--format md|csv|json] [--compare paper]`: the
// paper's metrics of the results OUT_DIR/<video>/result.json against the ground truth of
// DATA_ROOT/<category>/<video>/ (eval.hpp), printed as a table.
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "hoifit/error.hpp"
#include "hoifit/eval.hpp"

namespace hoifit::app {

namespace {

const char* kHelp =
    R"(usage: hoifit eval OUT_DIR --data DATA_ROOT [--format md|csv|json] [--compare paper]
Compares every video DATA_ROOT/<category>/<video>/ (its 3d_info.txt and jointstate.txt) with
OUT_DIR/<video>/result.json and prints the D3D-HOI paper's metrics (Table 2) per category,
their average and per video: orientation error (deg), location error (cm), part motion
error (deg; cm for storage_prismatic) and dimension error (cm), and the CAD accuracy (share
of videos whose chosen CAD model is the true one). Errors are averaged over the videos with
the right CAD model (as the paper) and, in a second table, over all evaluated videos. A
missing or unreadable result, or missing ground truth, is counted and listed as a failure.
  --data      the dataset root (DATA_ROOT/<category>/<video>/)
  --format    md (default): Markdown tables; csv: one table; json: everything
  --compare   paper: put the paper's Table 2 numbers beside ours
Exit status 0 when the report was printed (failures included); 2 for bad arguments or an
unreadable OUT_DIR or DATA_ROOT.
)";

}  // namespace

int cmd_eval(const std::vector<std::string>& argv) {
  Args args(argv, {"data", "format", "compare"}, {"help"});
  if (args.has("help")) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  if (args.positional().size() != 1) throw bad_input("expected one OUT_DIR (hoifit eval --help)");
  const std::filesystem::path out_dir = args.positional()[0];
  const std::filesystem::path data_root = args.required("data");
  const std::vector<std::string> formats = {"md", "csv", "json"};
  const std::string format = formats[args.choice("format", formats)];
  const bool compare_paper = args.has("compare");
  args.choice("compare", {"paper"});  // its only value

  const Evaluation evaluation = evaluate_results(out_dir, data_root);
  if (format == "md") {
    std::fputs(format_markdown(evaluation, compare_paper).c_str(), stdout);
  } else if (format == "csv") {
    std::fputs(format_csv(evaluation, compare_paper).c_str(), stdout);
  } else {
    std::fputs((evaluation_json(evaluation, compare_paper).dump(2) + "\n").c_str(), stdout);
  }
  // The Markdown report lists failures and notes itself; the other formats hold them as data,
  // so say on stderr that there are some.
  if (format != "md") {
    std::size_t failures = 0;
    for (const VideoEvaluation& v : evaluation.videos) failures += v.failed() ? 1 : 0;
    if (failures > 0) {
      std::fprintf(stderr, "hoifit eval: %zu of %zu videos failed (see their rows)\n", failures,
                   evaluation.videos.size());
    }
    for (const std::string& note : evaluation.notes) {
      std::fprintf(stderr, "hoifit eval: note: %s\n", note.c_str());
    }
  }
  return 0;
}

}  // namespace hoifit::app
