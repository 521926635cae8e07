// The cluster and benchmark scripts run the way a user runs them, on tiny synthetic data:
// scripts/slurm-batch.sh with the variables Slurm sets for a job array's task (there is no
// Slurm here: the script reads only those variables) on 4-frame clean videos, and
// scripts/bench-accuracy.sh's quickest run (one d3d video of its own), with its exit status
// when a fit fails. Every run is a few seconds (32 px masks, 3 iterations, the CPU backend).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "hoifit/fileio.hpp"
#include "hoifit/result.hpp"
#include "hoifit/synth.hpp"
#include "test_util.hpp"

namespace hoifit {
namespace {

namespace fs = std::filesystem;
using TempDir = test::TaggedTempDir<"hoifit_scripts">;

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// `text` as one shell word.
std::string q(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}
std::string q(const fs::path& path) { return q(path.string()); }

struct ScriptRun {
  int status = -1;  // -1: ended by a signal
  std::string out, err;
};

// `env VARIABLES... bash scripts/SCRIPT ARGS` from the source tree, with stdout and stderr in
// files under `logs`; HOIFIT is this build's binary unless `variables` sets it.
ScriptRun run_script(const std::string& script, const std::vector<std::string>& variables,
                     const std::vector<std::string>& args, const fs::path& logs) {
  fs::create_directories(logs);
  std::string command =
      "env -u SLURM_ARRAY_TASK_ID -u SLURM_ARRAY_TASK_COUNT -u "
      "SLURM_ARRAY_TASK_MIN -u SLURM_ARRAY_TASK_MAX -u SLURM_ARRAY_TASK_STEP "
      "-u SHARDS -u SLURM_CPUS_PER_TASK -u HOIFIT_FAULT -u HOIFIT_DEVICE -u HOIFIT_BACKEND "
      "-u BASH_ENV HOIFIT=" +
      q(std::string(HOIFIT_BINARY));
  for (const std::string& v : variables) command += " " + q(v);
  command += " bash " + q(fs::path(HOIFIT_SOURCE_DIR) / "scripts" / script);
  for (const std::string& a : args) command += " " + q(a);
  command += " >" + q(logs / "stdout.txt") + " 2>" + q(logs / "stderr.txt");
  const int raw = std::system(command.c_str());
  ScriptRun r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = slurp(logs / "stdout.txt");
  r.err = slurp(logs / "stderr.txt");
  EXPECT_TRUE(test::no_validation_messages(r.err)) << script;
  return r;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// `videos` clean microwave videos of 4 frames and their CAD models under `root`.
void write_tiny_dataset(const fs::path& root, uint32_t videos) {
  SynthOptions options;
  options.preset = SynthPreset::Clean;
  options.categories = {"microwave"};
  options.videos = videos;
  options.frames = 4;
  options.seed = 5;
  write_synth_dataset(root, options);
}

// The folders directly under `dir`, by name (sorted).
std::vector<std::string> folder_names(const fs::path& dir) {
  std::vector<std::string> names;
  if (!fs::is_directory(dir)) return names;
  for (const fs::path& p : list_directories(dir)) names.push_back(p.filename().string());
  return names;
}

// The Slurm variables of task `id` of an array 0..count-1.
std::vector<std::string> array_task(int id, int count) {
  return {"SLURM_ARRAY_TASK_ID=" + std::to_string(id),
          "SLURM_ARRAY_TASK_COUNT=" + std::to_string(count),
          "SLURM_ARRAY_TASK_MIN=0",
          "SLURM_ARRAY_TASK_MAX=" + std::to_string(count - 1),
          "SLURM_ARRAY_TASK_STEP=1",
          "HOIFIT_BACKEND=cpu"};
}

const std::vector<std::string> kQuick = {"--iters", "3", "--mask-size", "32", "--quiet"};

// An array of three tasks over three videos: task I fits video I (shard I/3 of the sorted
// list) into the shared OUT_DIR, and nothing else; a task run again skips its finished
// video and leaves its result byte for byte.
TEST(SlurmBatch, ArrayTasksFitEachVideoOnceAndRunAgainSkipsIt) {
  TempDir dir;
  write_tiny_dataset(dir.path() / "data", 3);
  const fs::path videos = dir.path() / "data" / "videos", cad = dir.path() / "data" / "cad";
  const fs::path out = dir.path() / "out";
  const std::vector<std::string> names = folder_names(videos / "microwave");
  ASSERT_EQ(names.size(), 3u);
  std::vector<std::string> args = {videos.string(), cad.string(), out.string()};
  args.insert(args.end(), kQuick.begin(), kQuick.end());
  for (int task = 0; task < 3; ++task) {
    const ScriptRun r = run_script("slurm-batch.sh", array_task(task, 3), args,
                                   dir.path() / ("logs" + std::to_string(task)));
    ASSERT_EQ(r.status, 0) << r.out << r.err;
    EXPECT_TRUE(contains(r.out, "task " + std::to_string(task) + "/3")) << r.out;
    EXPECT_TRUE(contains(r.out, "batch: 1 videos in this shard, 1 fitted")) << r.out;
    EXPECT_EQ(folder_names(out), std::vector<std::string>(names.begin(), names.begin() + task + 1));
    EXPECT_EQ(read_result(out / names[task] / "result.json").video, names[task]);
  }
  const std::string before = slurp(out / names[1] / "result.json");
  const ScriptRun again =
      run_script("slurm-batch.sh", array_task(1, 3), args, dir.path() / "again");
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_TRUE(contains(again.out, "0 fitted, 1 already done")) << again.out;
  EXPECT_EQ(slurp(out / names[1] / "result.json"), before);
}

// Arrays the script cannot map onto shards, refused with status 2 before any fit.
TEST(SlurmBatch, RefusesArraysItCannotMapOntoShards) {
  TempDir dir;
  const fs::path out = dir.path() / "out";
  const std::vector<std::string> args = {"data", "cad", out.string()};
  struct Case {
    std::vector<std::string> variables;
    const char* message;
  };
  const Case cases[] = {
      {{}, "not a Slurm array task"},
      {{"SLURM_ARRAY_TASK_ID=1", "SLURM_ARRAY_TASK_COUNT=2", "SLURM_ARRAY_TASK_MIN=1"},
       "numbered from 0"},
      {{"SLURM_ARRAY_TASK_ID=0", "SLURM_ARRAY_TASK_COUNT=2", "SLURM_ARRAY_TASK_STEP=2"}, "step 1"},
      {{"SLURM_ARRAY_TASK_ID=0", "SLURM_ARRAY_TASK_COUNT=7", "SLURM_ARRAY_TASK_MAX=10"},
       "without gaps"},
      {{"SLURM_ARRAY_TASK_ID=0", "SHARDS=x"}, "not a positive integer"},
      {{"SLURM_ARRAY_TASK_ID=4", "SHARDS=4"}, "not below the shard count 4"},
  };
  int n = 0;
  for (const Case& c : cases) {
    const ScriptRun r =
        run_script("slurm-batch.sh", c.variables, args, dir.path() / std::to_string(n++));
    EXPECT_EQ(r.status, 2) << c.message << ": " << r.err;
    EXPECT_TRUE(contains(r.err, c.message)) << r.err;
  }
  const ScriptRun usage = run_script("slurm-batch.sh", array_task(0, 1), {"data"}, dir.path());
  EXPECT_EQ(usage.status, 2);
  EXPECT_TRUE(contains(usage.err, "usage:")) << usage.err;
  EXPECT_FALSE(fs::exists(out));
}

// bench-accuracy's quickest run (one category, one video): status 0 and both tables, with
// and without the human-object terms; then the same run with a hoifit whose batch reports
// a failed video (a wrapper that exits 1 after the real batch): the tables still, then
// status 1 and the runs named.
TEST(BenchAccuracy, QuickRunPrintsBothTablesAndFailsWhenAFitFails) {
  TempDir dir;
  const fs::path out = dir.path() / "bench";
  const std::vector<std::string> args = {"--videos",  "1",   "--categories", "microwave",
                                         "--iters",   "3",   "--mask-size",  "32",
                                         "--backend", "cpu", "--out",        out.string()};
  const ScriptRun r = run_script("bench-accuracy.sh", {}, args, dir.path() / "ok");
  ASSERT_EQ(r.status, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "## With the human-object terms")) << r.out;
  EXPECT_TRUE(contains(r.out, "## Without them (facing=0, contact=0, depth=0")) << r.out;
  EXPECT_TRUE(contains(r.out, "| microwave | 1 | 0 |")) << r.out;
  EXPECT_TRUE(fs::is_regular_file(out / "eval-hoi.json"));
  EXPECT_TRUE(fs::is_regular_file(out / "eval-no-hoi.json"));

  const fs::path wrapper = dir.path() / "hoifit-failing";
  test::write_text(wrapper, "#!/bin/sh\n" + q(std::string(HOIFIT_BINARY)) +
                                " \"$@\"; status=$?\n[ \"$1\" = batch ] && exit 1\nexit $status\n");
  fs::permissions(wrapper, fs::perms::owner_all);
  const ScriptRun failing =
      run_script("bench-accuracy.sh", {"HOIFIT=" + wrapper.string()}, args, dir.path() / "fail");
  EXPECT_EQ(failing.status, 1) << failing.err;
  EXPECT_TRUE(contains(failing.out, "## Without them")) << failing.out;
  EXPECT_TRUE(contains(failing.err, "videos failed in " + (out / "results-hoi").string() + " " +
                                        (out / "results-no-hoi").string()))
      << failing.err;
}

}  // namespace
}  // namespace hoifit
