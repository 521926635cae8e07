// hoifit CLI: stopping a long command on request. While a StopGuard lives, SIGINT (Ctrl-C)
// and SIGTERM (kill, and Slurm's scancel and time limit) set stop_flag() instead of ending
// the process: the search stops after its current iteration, batch after its current
// video's iteration, render before its next picture or at once while ffmpeg runs (killing
// it), synth before its next video; whatever was interrupted leaves nothing partial behind
// (its temporary files are removed; synth's finished videos stay, each whole). main() then
// says so and ends the process by the same signal (end_by_stop_signal: the shell sees 130
// or 143, and a shell loop running hoifit stops too, as it would had hoifit died at once).
// The first signal prints one line saying it is stopping; a second one ends the process at
// once (the signal's default action), for when the current step takes too long. A signal
// the process was started with ignored (SIGINT for `cmd &` in a non-interactive shell, or
// `trap '' TERM`) stays ignored.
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
// and returns the exit status, 128 + the signal (130 when no signal is known).
int report_interrupted(const std::string& command);

// For main(), after report_interrupted: ends the process by the signal that set the flag,
// with its default action (stdout and stderr flushed first); returns when there was none.
void end_by_stop_signal();

}  // namespace hoifit::app
