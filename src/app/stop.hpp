// hoifit CLI: stopping a long command on request. While a StopGuard lives, SIGINT (Ctrl-C)
// and SIGTERM (kill, and Slurm's scancel and time limit) set stop_flag() instead of ending
// the process: the search stops after its current iteration, batch after its current
// video's iteration, render before its next picture or at once while ffmpeg runs (killing
// it); whatever was interrupted leaves nothing partial behind (its temporary files are
// removed) and main() exits with 128 + the signal's number (130, 143) after saying so. The
// first signal prints one line saying it is stopping; a second one ends the process at once
// (the signal's default action), for when the current step takes too long. A signal the
// process was started with ignored (nohup, `cmd &` in a script) stays ignored.
#pragma once
#include <atomic>
#include <string>

namespace hoifit::app {

class StopGuard {
 public:
  StopGuard();
  ~StopGuard();
  StopGuard(const StopGuard&) = delete;
  StopGuard& operator=(const StopGuard&) = delete;
};

// Set by the first SIGINT or SIGTERM while a StopGuard lives; never cleared.
const std::atomic<bool>* stop_flag();

// The signal that set stop_flag() (SIGINT or SIGTERM), 0 when none did.
int stop_signal();

// For main(): prints "hoifit COMMAND: interrupted by SIG...; nothing partial was written"
// (and `detail` on a second line when given) and returns the exit status, 128 + the signal
// (130 when no signal is known).
int report_interrupted(const std::string& command, const std::string& detail = "");

}  // namespace hoifit::app
