// Issue 7's hardening items that the other test files do not cover, on `hoifit` run as a
// child process the way a user runs it: SIGINT and SIGTERM during fit, batch, render and
// synth (exit 130 or 143, nothing partial written, ffmpeg killed; a SIGINT ignored at start
// stays ignored), degenerate CAD refused at load naming the file, options and inputs out of
// range refused with exit status 2 and no output, fit and batch writing nothing outside
// --out, and paths with spaces and non-ASCII names. (Covered elsewhere: SIGKILL + --resume,
// shards and the injected device faults in test_search.cpp; the CAD checks one by one in
// test_cad.cpp.) Every run is tiny (one 4-frame clean video, 32 px masks, one model, part
// and hand) so that each test takes a few seconds (more under ASan).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "hoifit/cad.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/result.hpp"
#include "hoifit/synth.hpp"
#include "hoifit/synth_cad.hpp"
#include "test_util.hpp"

extern char** environ;

namespace hoifit {
namespace {

namespace fs = std::filesystem;
using TempDir = test::TaggedTempDir<"hoifit_hardening">;
using Strings = std::vector<std::string>;

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// How a child runs: its working directory (empty: the test's), variables set in its
// environment (NAME=VALUE, replacing the inherited ones), and where its stdout and stderr go.
struct Launch {
  fs::path cwd;
  Strings env;
  fs::path out, err;
  // A signal started ignored (0: none), as SIGINT is for `cmd &` in a script and SIGTERM
  // under some job runners and nohup-like wrappers.
  int ignored = 0;
};

struct Outcome {
  int exit_code = -1;   // -1 when a signal ended it
  int term_signal = 0;  // the signal that ended it, 0 when it exited
  std::string out, err;
};

// HOIFIT_BINARY with `args`, started by fork + execve (no shell: the arguments reach it as
// they are, spaces and all), with every signal unblocked and default-handled.
class Child {
 public:
  Child(const Strings& args, Launch how) : how_(std::move(how)) {
    std::vector<std::string> env;
    for (char** e = environ; *e != nullptr; ++e) {
      const std::string entry(*e);
      bool replaced = false;
      for (const std::string& set : how_.env) {
        replaced =
            replaced || entry.substr(0, entry.find('=') + 1) == set.substr(0, set.find('=') + 1);
      }
      if (!replaced) env.push_back(entry);
    }
    env.insert(env.end(), how_.env.begin(), how_.env.end());
    Strings argv = {HOIFIT_BINARY};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> argv_c, env_c;
    for (std::string& a : argv) argv_c.push_back(a.data());
    for (std::string& e : env) env_c.push_back(e.data());
    argv_c.push_back(nullptr);
    env_c.push_back(nullptr);
    const std::string out = how_.out.string(), err = how_.err.string(), cwd = how_.cwd.string();
    const int ignored = how_.ignored;
    pid_ = ::fork();
    if (pid_ == 0) {  // only async-signal-safe calls from here on
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      ::signal(SIGINT, ignored == SIGINT ? SIG_IGN : SIG_DFL);
      ::signal(SIGTERM, ignored == SIGTERM ? SIG_IGN : SIG_DFL);
      const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (o < 0 || e < 0 || ::dup2(o, 1) < 0 || ::dup2(e, 2) < 0) ::_exit(126);
      if (!cwd.empty() && ::chdir(cwd.c_str()) != 0) ::_exit(126);
      ::execve(argv_c[0], argv_c.data(), env_c.data());
      ::_exit(127);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }

  bool started() const { return pid_ > 0; }
  std::string err_so_far() const { return slurp(how_.err); }
  bool send(int sig) const { return pid_ > 0 && ::kill(pid_, sig) == 0; }

  // Waits for the end (killing it after `limit`) and collects its output.
  Outcome wait(std::chrono::seconds limit = std::chrono::seconds(300)) {
    Outcome r;
    int status = 0;
    const auto deadline = std::chrono::steady_clock::now() + limit;
    while (pid_ > 0) {
      const pid_t done = ::waitpid(pid_, &status, WNOHANG);
      if (done == pid_) {
        pid_ = -1;
        if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
        if (WIFSIGNALED(status)) r.term_signal = WTERMSIG(status);
      } else if (done < 0 && errno != EINTR) {
        pid_ = -1;
      } else if (std::chrono::steady_clock::now() > deadline) {
        ADD_FAILURE() << "hoifit still running after " << limit.count() << " s: killed";
        ::kill(pid_, SIGKILL);
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
    r.out = slurp(how_.out);
    r.err = slurp(how_.err);
    return r;
  }

 private:
  Launch how_;
  pid_t pid_ = -1;
};

// Every entry under `dir` (files and folders, relative, sorted); none when it is absent.
Strings entries_under(const fs::path& dir) {
  Strings out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    out.push_back(fs::relative(e.path(), dir).string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// One tiny clean synthetic video of a category with its CAD models under `root`
// (root/videos/<category>/<video>/, root/cad/), and the arguments of a quick fit of it.
struct TinyData {
  fs::path root, videos, cad, video;
  std::string model;

  explicit TinyData(const fs::path& where, const std::string& category = "microwave",
                    uint32_t video_count = 1)
      : root(where) {
    SynthOptions options;
    options.preset = SynthPreset::Clean;
    options.categories = {category};
    options.videos = video_count;
    options.frames = 4;
    options.seed = 9;
    write_synth_dataset(root, options);
    videos = root / "videos";
    cad = root / "cad";
    video = fs::directory_iterator(videos / category)->path();
    model = list_cad_models(cad, category).at(0);
  }
  // --cad and the quick settings; `iters` Adam iterations.
  Strings quick(const std::string& iters = "3") const {
    return {"--cad", cad.string(), "--backend", "cpu", "--iters", iters, "--mask-size", "32",
            "--model", model, "--part", "0", "--hand", "left"};
  }
};

Strings concat(Strings a, const Strings& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// Runs hoifit to its end with stdout and stderr in `logs`.
Outcome run(const Strings& args, const fs::path& logs, Launch how = {}) {
  how.out = logs / "stdout.txt";
  how.err = logs / "stderr.txt";
  Child child(args, how);
  EXPECT_TRUE(child.started());
  return child.wait();
}

// The sub-folders of `dir`, none when it does not exist (yet).
std::vector<fs::path> list_directories_or_none(const fs::path& dir) {
  std::error_code ec;
  return fs::is_directory(dir, ec) ? list_directories(dir) : std::vector<fs::path>{};
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Starts `args` and waits until its progress lines show the search iterating (without
// --quiet a line comes every tenth of the iterations: the signal comes after the first, at
// iteration 30 of 300, which leaves the other 270, about 2 s in a Release build and far
// more under ASan, for it to arrive).
void start_and_wait_for_iterations(Child& child) {
  ASSERT_TRUE(child.started());
  bool iterating = false;
  for (int i = 0; i < 6000 && !iterating; ++i) {  // up to 2 minutes (ASan is slow)
    const std::string err = child.err_so_far();
    iterating = err.find("iteration ") != std::string::npos;
    ASSERT_EQ(err.find("iteration 300/300"), std::string::npos) << "finished before the signal";
    if (!iterating) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(iterating) << child.err_so_far();
}

// `sig` once the search is iterating: "stop after the current iteration, write nothing
// partial, say so, then end by the same signal" (the shell's 130 for SIGINT, 143 for
// SIGTERM, Slurm's at a time limit; ending by the signal, not exit(130), lets a shell loop
// around hoifit stop too).
// `out` must hold `expected` afterwards (nothing, by default).
Outcome expect_signal_stops(const Strings& args, const fs::path& out, const fs::path& logs,
                            int sig = SIGINT, const Strings& expected = {}) {
  Launch how;
  how.out = logs / "stdout.txt";
  how.err = logs / "stderr.txt";
  Child child(args, how);
  start_and_wait_for_iterations(child);
  if (::testing::Test::HasFatalFailure()) return {};
  EXPECT_TRUE(child.send(sig));
  const Outcome r = child.wait();
  EXPECT_EQ(r.term_signal, sig) << "exit " << r.exit_code << ": " << r.err;
  const std::string name = sig == SIGINT ? "SIGINT" : "SIGTERM";
  EXPECT_TRUE(contains(r.err, "stopping after the current step")) << r.err;
  EXPECT_TRUE(contains(r.err, "interrupted by " + name + "; nothing partial was written")) << r.err;
  EXPECT_EQ(r.err.find("iteration 300/300"), std::string::npos) << r.err;
  EXPECT_EQ(entries_under(out), expected) << "in " << out;
  return r;
}

TEST(HardeningSigint, FitStopsWithStatus130AndWritesNothing) {
  TempDir dir;
  const TinyData data(dir.path() / "data");
  const fs::path out = dir.path() / "out";
  expect_signal_stops(
      concat({"fit", data.video.string(), "--out", out.string()}, data.quick("300")), out,
      dir.path());
}

TEST(HardeningSigint, BatchStopsWithStatus130AndWritesNothing) {
  TempDir dir;
  const TinyData data(dir.path() / "data");
  const fs::path out = dir.path() / "out";
  expect_signal_stops(
      concat({"batch", data.videos.string(), "--out", out.string()}, data.quick("300")), out,
      dir.path());
}

// SIGTERM (kill's default, scancel's, and Slurm's at the job's time limit) stops batch as
// SIGINT does, with status 143 and how many videos are done for --resume: here the first of
// two videos was fitted before (a quick fit), the batch with --resume skips it and is
// stopped during the second, whose folder is left out; the first's result stays as it was.
TEST(HardeningSigint, BatchStopsOnSigtermWithStatus143AndSaysHowToGoOn) {
  TempDir dir;
  const TinyData data(dir.path() / "data", "microwave", 2);
  const fs::path out = dir.path() / "out";
  const std::vector<fs::path> videos = list_directories(data.videos / "microwave");
  ASSERT_EQ(videos.size(), 2u);
  const fs::path first = videos[0];  // batch's order
  const Outcome fitted =
      run(concat({"fit", first.string(), "--out", out.string(), "--quiet"}, data.quick("3")),
          dir.path());
  ASSERT_EQ(fitted.exit_code, 0) << fitted.err;
  const Strings before = entries_under(out);
  const std::string result = slurp(out / first.filename() / "result.json");
  ASSERT_FALSE(result.empty());
  const Outcome r = expect_signal_stops(
      concat({"batch", data.videos.string(), "--out", out.string(), "--resume"}, data.quick("300")),
      out, dir.path(), SIGTERM, before);
  EXPECT_TRUE(contains(r.err,
                       "stopped with 1 of this shard's 2 videos done (0 fitted by this "
                       "run, 0 failed); run it again with --resume"))
      << r.err;
  EXPECT_EQ(slurp(out / first.filename() / "result.json"), result);
}

// A signal ignored when hoifit starts stays ignored (SIGINT: `cmd &` in a non-interactive
// shell; SIGTERM: a wrapper that means hoifit to outlive it): the fit goes on to its end and
// writes its result.
void expect_ignored_signal_stays_ignored(int sig) {
  TempDir dir;
  const TinyData data(dir.path() / "data");
  const fs::path out = dir.path() / "out";
  Launch how;
  how.out = dir.path() / "stdout.txt";
  how.err = dir.path() / "stderr.txt";
  how.ignored = sig;
  Child child(concat({"fit", data.video.string(), "--out", out.string()}, data.quick("300")), how);
  start_and_wait_for_iterations(child);
  if (::testing::Test::HasFatalFailure()) return;
  EXPECT_TRUE(child.send(sig));
  const Outcome r = child.wait();
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(contains(r.err, "stopping")) << r.err;
  EXPECT_TRUE(fs::is_regular_file(out / data.video.filename() / "result.json"));
}

TEST(HardeningSigint, SigintIgnoredAtStartStaysIgnored) {
  expect_ignored_signal_stays_ignored(SIGINT);
}

TEST(HardeningSigint, SigtermIgnoredAtStartStaysIgnored) {
  expect_ignored_signal_stays_ignored(SIGTERM);
}

// SIGINT while render waits for ffmpeg (a stand-in on PATH: a wrapper script whose child,
// a minute's sleep in the background, records its pid; ffmpeg runs in its own process
// group, which a terminal's Ctrl-C does not reach): ffmpeg's whole group is killed at once,
// the child too, hoifit ends by SIGINT, and the output folder is left as it was (here: not
// made at all), no staging folder in it.
TEST(HardeningSigint, RenderKillsFfmpegAndLeavesNothing) {
  TempDir dir;
  const TinyData data(dir.path() / "data");
  const fs::path fits = dir.path() / "fits", pictures = dir.path() / "pictures";
  const Outcome fitted =
      run(concat({"fit", data.video.string(), "--out", fits.string(), "--quiet"}, data.quick("3")),
          dir.path());
  ASSERT_EQ(fitted.exit_code, 0) << fitted.err;
  const fs::path bin = dir.path() / "bin", pid_file = dir.path() / "sleep.pid";
  fs::create_directories(bin);
  {
    std::ofstream script(bin / "ffmpeg");
    script << "#!/bin/sh\nsleep 60 &\necho $! > '" << pid_file.string() << ".tmp'\nmv '"
           << pid_file.string() << ".tmp' '" << pid_file.string() << "'\nwait\n";
  }
  fs::permissions(bin / "ffmpeg", fs::perms::owner_all);
  Launch how;
  how.out = dir.path() / "stdout.txt";
  how.err = dir.path() / "stderr.txt";
  const char* path = std::getenv("PATH");
  how.env = {"PATH=" + bin.string() + ":" + (path != nullptr ? path : "/usr/bin:/bin")};
  Child child({"render", (fits / data.video.filename()).string(), "--video", data.video.string(),
               "--cad", data.cad.string(), "--out", pictures.string()},
              how);
  ASSERT_TRUE(child.started());
  for (int i = 0; i < 6000 && !fs::exists(pid_file); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(fs::exists(pid_file)) << child.err_so_far();
  const pid_t sleeper = pid_t(std::stol(slurp(pid_file)));
  const auto sent = std::chrono::steady_clock::now();
  EXPECT_TRUE(child.send(SIGINT));
  const Outcome r = child.wait(std::chrono::seconds(30));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - sent).count();
  EXPECT_EQ(r.term_signal, SIGINT) << "exit " << r.exit_code << ": " << r.err;
  EXPECT_LT(seconds, 20.0) << "ffmpeg was not killed: the render waited for it";
  EXPECT_TRUE(contains(r.err, "interrupted by SIGINT; nothing partial was written")) << r.err;
  EXPECT_EQ(entries_under(pictures), Strings{});
  EXPECT_FALSE(fs::exists(pictures)) << "the folder render made is removed again";
  // The wrapper's child, killed with the group (a zombie until init reaps it: give it a
  // moment, then it must be gone).
  bool gone = false;
  for (int i = 0; i < 250 && !gone; ++i) {
    gone = ::kill(sleeper, 0) != 0;
    if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(gone) << "ffmpeg's child " << sleeper << " still runs";
  if (!gone) ::kill(sleeper, SIGKILL);
}

// SIGINT while synth writes a dataset: it stops before its next video, says the dataset is
// incomplete, ends by SIGINT, and what it wrote is whole (every video folder it left reads
// as a usable video); no temporary file or folder is left.
TEST(HardeningSigint, SynthStopsBetweenVideosLeavingWholeOnes) {
  TempDir dir;
  const fs::path out = dir.path() / "synth";
  Launch how;
  how.out = dir.path() / "stdout.txt";
  how.err = dir.path() / "stderr.txt";
  Child child({"synth", "--out", out.string(), "--categories", "all", "--videos", "20", "--frames",
               "12", "--preset", "clean"},
              how);
  ASSERT_TRUE(child.started());
  const fs::path first = out / "videos" / synth_categories().at(0);
  for (int i = 0; i < 6000 && list_directories_or_none(first).empty(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_TRUE(child.send(SIGINT));
  const Outcome r = child.wait();
  EXPECT_EQ(r.term_signal, SIGINT) << "exit " << r.exit_code << ": " << r.err;
  EXPECT_TRUE(contains(r.err, "interrupted by SIGINT; nothing partial was written")) << r.err;
  EXPECT_TRUE(contains(r.err, "the dataset is not complete")) << r.err;
  std::size_t videos = 0;
  fs::create_directories(dir.path() / "inspect");
  for (const std::string& entry : entries_under(out)) {
    EXPECT_NE(fs::path(entry).filename().string().front(), '.') << entry;
    const fs::path path = out / entry;
    if (path.parent_path().parent_path() == out / "videos" && fs::is_directory(path)) {
      ++videos;
      const Outcome inspect = run({"inspect", path.string()}, dir.path() / "inspect");
      EXPECT_EQ(inspect.exit_code, 0) << entry << ": " << inspect.out << inspect.err;
    }
  }
  EXPECT_GE(videos, 1u);
  EXPECT_LT(videos, 9u * 20u) << "finished before SIGINT";
}

// A refused run: exit status 2, one line on stderr holding every part, nothing in `out`.
void expect_refused(const Outcome& r, const Strings& parts, const fs::path& out) {
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(
      test::message_has(r.err.substr(0, r.err.size() - (r.err.ends_with('\n') ? 1 : 0)), parts));
  EXPECT_EQ(entries_under(out), Strings{}) << "in " << out;
}

TEST(HardeningCad, DegenerateModelsAreRefusedAtLoadNamingTheFile) {
  TempDir dir;
  const TinyData data(dir.path() / "data");
  const std::string category = "microwave";
  struct Case {
    const char* what;
    const char* mesh;    // the part mesh changed, under final/
    const char* text;    // its new content, or appended to it
    bool append;
    const char* problem;
  };
  const Case cases[] = {
      {"zero-area face", "1_rescaled_sapien.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf -3 -2 -1\n", true,
       "has zero area"},
      {"part without vertices", "0_rescaled_sapien.obj", "# no vertices\n", false, "no vertices"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const fs::path cad = dir.path() / (std::string("cad ") + c.mesh);
    fs::copy(data.cad, cad, fs::copy_options::recursive);
    const fs::path mesh = cad / category / data.model / "final" / c.mesh;
    ASSERT_TRUE(fs::is_regular_file(mesh));
    std::ofstream(mesh, c.append ? std::ios::app : std::ios::trunc) << c.text;
    const fs::path out = dir.path() / "out";
    Strings args = data.quick();
    args[1] = cad.string();
    const Outcome r =
        run(concat({"fit", data.video.string(), "--out", out.string()}, args), dir.path());
    expect_refused(r, {mesh.string() + ": ", c.problem}, out);
  }
}

TEST(HardeningOptions, OutOfRangeOptionsAndInputsAreRefusedWithStatus2) {
  TempDir dir;
  const TinyData data(dir.path() / "data");
  const fs::path out = dir.path() / "out";
  const fs::path mesh = dir.path() / "tri.obj";
  test::write_text(mesh, "v 0 0 100\nv 10 0 100\nv 0 10 100\nf 1 2 3\n");
  const Strings fit = concat({"fit", data.video.string(), "--out", out.string()}, data.quick());
  const Strings batch =
      concat({"batch", data.videos.string(), "--out", out.string()}, data.quick());
  const Strings silhouette = {"silhouette", "--mesh", mesh.string(), "--fx", "60", "--fy", "60",
                              "--cx", "32", "--cy", "24", "--width", "64", "--height", "48",
                              "--out", out.string()};
  // Later occurrences of an option replace earlier ones (the parser keeps the last). Not
  // repeated here: fit --weights mask=-1 and silhouette --sigma -1 (test_search.cpp,
  // test_cli.cpp). Each run costs a process start (~0.5 s), so the list is short.
  const std::vector<std::tuple<Strings, Strings, Strings>> cases = {
      {fit, {"--iters", "0"}, {"option --iters: 0 out of range"}},
      {fit, {"--lr", "-0.1"}, {"option --lr: -0.1 out of range"}},
      {fit, {"--mask-size", "100000"}, {"option --mask-size: 100000 out of range"}},
      {fit, {"--weights", "mask=nan"}, {"--weights: weight 'mask' must be a finite number >= 0"}},
      {batch, {"--iters", "0"}, {"option --iters: 0 out of range"}},
      {batch, {"--shard", "3/2"}, {"--shard must be I/N with 0 <= I < N, not '3/2'"}},
      {batch, {"--shard", "-1/2"}, {"--shard must be I/N", "'-1/2'"}},
      {silhouette, {"--sigma", "0"}, {"option --sigma: 0 out of range"}},
      {silhouette,
       {"--width", "100000", "--height", "100000"},
       {"option --width: 100000 out of range"}},
      {{"demo", "--out", out.string(), "--backend", "cpu"},
       {"--iters", "0"},
       {"option --iters: 0 out of range"}},
  };
  for (const auto& [command, bad, parts] : cases) {
    SCOPED_TRACE(command[0] + " " + bad[0] + " " + bad[1]);
    expect_refused(run(concat(command, bad), dir.path()), parts, out);
  }
  // A mask file whose header says 100000 x 100000 (10 GB) with no data: refused at once.
  const fs::path big = dir.path() / "big" / "microwave" / data.video.filename();
  fs::create_directories(big.parent_path());
  fs::copy(data.video, big, fs::copy_options::recursive);
  std::string header = "{'descr': '|u1', 'fortran_order': False, 'shape': (100000, 100000), }";
  header.resize(117, ' ');
  header += '\n';
  const fs::path mask = big / "gt_mask" / "0000_object_mask.npy";
  std::ofstream(mask, std::ios::binary | std::ios::trunc)
      << std::string("\x93NUMPY\x01\x00", 8) << char(header.size() & 0xff)
      << char(header.size() >> 8) << header;
  expect_refused(
      run(concat({"fit", big.string(), "--out", out.string()}, data.quick()), dir.path()),
      {mask.string() + ": ", "expected 10000000000 bytes"}, out);
}

// What a file tree holds: every entry with its size and modification time (folders: 0).
using Snapshot = std::map<std::string, std::pair<std::uintmax_t, fs::file_time_type>>;
Snapshot snapshot(const fs::path& dir) {
  Snapshot s;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    s[fs::relative(e.path(), dir).string()] = {e.is_regular_file() ? e.file_size() : 0,
                                                e.last_write_time()};
  }
  return s;
}

TEST(HardeningOutput, FitAndBatchWriteNothingOutsideOut) {
  TempDir dir;
  const TinyData data(dir.path() / "data");
  // The working directory, HOME and TMPDIR are empty folders of their own; the inputs are
  // compared before and after. (The CPU backend: a Vulkan driver may keep a shader cache
  // under HOME, which is the driver's doing, not hoifit's.)
  Launch how;
  how.cwd = dir.path() / "cwd";
  for (const char* d : {"cwd", "home", "tmp", "logs"}) fs::create_directories(dir.path() / d);
  how.env = {"HOME=" + (dir.path() / "home").string(), "TMPDIR=" + (dir.path() / "tmp").string()};
  const Snapshot before = snapshot(data.root);
  const std::string video = data.video.filename().string();
  const fs::path fit_out = dir.path() / "out" / "fit", batch_out = dir.path() / "out" / "batch";
  Outcome r = run(concat({"fit", data.video.string(), "--out", fit_out.string()}, data.quick()),
                  dir.path() / "logs", how);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run(concat({"batch", data.videos.string(), "--out", batch_out.string()}, data.quick()),
          dir.path() / "logs", how);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // A relative --out is under the working directory, and only there.
  r = run(concat({"fit", data.video.string(), "--out", "rel"}, data.quick()), dir.path() / "logs",
          how);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Strings one_result = {video, video + "/result.json"};
  EXPECT_EQ(entries_under(fit_out), one_result);
  EXPECT_EQ(entries_under(batch_out), one_result);
  EXPECT_EQ(entries_under(how.cwd),
            (Strings{"rel", "rel/" + video, "rel/" + video + "/result.json"}));
  EXPECT_EQ(entries_under(dir.path() / "home"), Strings{});
  EXPECT_EQ(entries_under(dir.path() / "tmp"), Strings{});
  EXPECT_EQ(entries_under(dir.path() / "out"),
            (Strings{"batch", "batch/" + video, "batch/" + video + "/result.json", "fit",
                     "fit/" + video, "fit/" + video + "/result.json"}));
  EXPECT_TRUE(snapshot(data.root) == before) << "the inputs under " << data.root << " changed";
}

// --threads N sizes the CPU renderer as well as the energy terms' pool (the renderer used
// all hardware threads whatever --threads said); --verbose says so. 3: not the count of a
// 2-core machine's hardware threads, nor of most others'.
TEST(HardeningOutput, ThreadsSizeTheRendererToo) {
  TempDir dir;
  const TinyData data(dir.path() / "data");
  const fs::path out = dir.path() / "out";
  for (const char* command : {"fit", "batch"}) {
    const fs::path input = std::string(command) == "fit" ? data.video : data.videos;
    const Outcome r =
        run(concat({command, input.string(), "--out", out.string(), "--threads", "3", "--verbose"},
                   data.quick()),
            dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(contains(r.err, "hoifit " + std::string(command) +
                                    ": backend cpu; host threads: 3 for the energy terms, 3 for "
                                    "the renderer\n"))
        << r.err;
  }
}

// A video whose output folder cannot be made fails before its fit, named, and the batch
// goes on to its summary; --resume refits a result.json that is another video's.
bool contains_all(const std::string& text, const Strings& parts) {
  return std::all_of(parts.begin(), parts.end(),
                     [&](const std::string& p) { return text.find(p) != std::string::npos; });
}

TEST(HardeningOutput, BatchReportsAnUnwritableVideoAndResumeChecksTheVideo) {
  TempDir dir;
  const TinyData data(dir.path() / "data");
  const std::string video = data.video.filename().string();
  const fs::path out = dir.path() / "out";
  fs::create_directories(out);
  test::write_text(out / video, "a file where the video's folder would go");
  const Strings batch =
      concat({"batch", data.videos.string(), "--out", out.string()}, data.quick());
  Outcome r = run(batch, dir.path());
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_TRUE(contains_all(r.err, {video, "FAILED", "cannot create the output folder"})) << r.err;
  EXPECT_TRUE(contains_all(r.out, {"1 videos in this shard, 0 fitted", "1 failed"})) << r.out;

  // A readable result of another video where this one's belongs: fitted again.
  fs::remove(out / video);
  r = run(concat(batch, {"--resume"}), dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  FitResult other = read_result(out / video / "result.json");
  other.video = "b004-9999";
  write_result(out / video / "result.json", other);
  r = run(concat(batch, {"--resume"}), dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains_all(r.out, {"1 fitted, 0 already done"})) << r.out;
  EXPECT_EQ(read_result(out / video / "result.json").video, video);
  r = run(concat(batch, {"--resume"}), dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains_all(r.out, {"0 fitted, 1 already done, 0 failed"})) << r.out;
  EXPECT_FALSE(contains_all(r.err, {"other settings"})) << r.err;
  // The same with other settings: kept still, and said (the result's and this run's values).
  const std::string finished = slurp(out / video / "result.json");
  Strings other_settings = concat(batch, {"--resume", "--weights", "facing=0.25"});
  other_settings[std::find(other_settings.begin(), other_settings.end(), "3") -
                 other_settings.begin()] = "4";  // --iters 4
  r = run(other_settings, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains_all(r.out, {"0 fitted, 1 already done (1 with other settings)"})) << r.out;
  EXPECT_TRUE(contains_all(r.err, {"--resume keeps " + (out / video / "result.json").string(),
                                   "fitted with other settings (iterations 3, now 4; ",
                                   "weights.facing 0.5, now 0.25", "a new --out"}))
      << r.err;
  EXPECT_EQ(slurp(out / video / "result.json"), finished);

  // A fit that fails after its output folder was made (no such model) leaves no folder.
  Strings no_model =
      concat({"fit", data.video.string(), "--out", (dir.path() / "o2").string()}, data.quick());
  no_model[std::find(no_model.begin(), no_model.end(), data.model) - no_model.begin()] = "99999";
  r = run(no_model, dir.path());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains_all(r.err, {"no CAD model '99999'"})) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "o2"));
}

TEST(HardeningPaths, SpacesAndNonAsciiNamesWork) {
  TempDir dir;
  // Data root, video folder (its category from the parent folder), CAD root and output all
  // with spaces and non-ASCII (UTF-8) characters.
  const TinyData data(dir.path() / "dätä ü");
  const fs::path video = data.video.parent_path() / "vidéo 1 ü";
  fs::rename(data.video, video);
  const fs::path cad = dir.path() / "cad dir é";
  fs::rename(data.cad, cad);
  Strings quick = data.quick();
  quick[1] = cad.string();
  const fs::path out = dir.path() / "out ü é";
  Outcome r =
      run(concat({"fit", video.string(), "--out", (out / "fit").string()}, quick), dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const FitResult fitted = read_result(out / "fit" / "vidéo 1 ü" / "result.json");
  EXPECT_EQ(fitted.video, "vidéo 1 ü");
  EXPECT_EQ(fitted.category, "microwave");
  r = run(concat({"batch", data.videos.string(), "--out", (out / "batch").string()}, quick),
          dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_result(out / "batch" / "vidéo 1 ü" / "result.json").video, "vidéo 1 ü");
  // A folder name that is not UTF-8 (Latin-1 "ü") cannot be recorded in result.json (JSON
  // is UTF-8): refused before the fit, naming the folder, instead of failing after it.
  const fs::path latin1 = video.parent_path() / "b004-\xfc";
  fs::rename(video, latin1);
  const fs::path refused = dir.path() / "refused";
  r = run(concat({"fit", latin1.string(), "--out", refused.string()}, quick), dir.path());
  expect_refused(r, {latin1.string() + ": folder name 'b004-\\xfc' is not valid UTF-8"}, refused);
}

}  // namespace
}  // namespace hoifit
