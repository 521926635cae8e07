// hoifit CLI: SIGINT and SIGTERM as a stop request (stop.hpp).
#include "app/stop.hpp"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace hoifit::app {
namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
constexpr int kSignals[] = {SIGINT, SIGTERM};
static_assert(std::atomic<int>::is_always_lock_free && std::atomic<bool>::is_always_lock_free,
              "the handler may only touch lock-free atomics");

// Async-signal-safe only: atomics, write, sigaction, raise; errno is the interrupted
// code's and is left as it was.
extern "C" void on_stop_signal(int sig) {
  const int saved_errno = errno;
  int none = 0;
  if (!g_signal.compare_exchange_strong(none, sig)) {
    // The second request: the default action (the process ends now).
    struct sigaction action {};
    action.sa_handler = SIG_DFL;
    sigemptyset(&action.sa_mask);
    sigaction(sig, &action, nullptr);
    raise(sig);
    return;
  }
  g_stop.store(true);
  static const char kLine[] =
      "hoifit: stopping after the current step (send the signal again to stop at once)\n";
  const ssize_t ignored = ::write(2, kLine, sizeof kLine - 1);
  (void)ignored;
  errno = saved_errno;
}

struct sigaction g_previous[sizeof kSignals / sizeof kSignals[0]];
int g_guards = 0;  // StopGuards alive (one per command, on the main thread)

}  // namespace

StopGuard::StopGuard() {
  if (g_guards++ > 0) return;
  // A new outermost guard (a second command in one process) starts with no request.
  g_stop.store(false);
  g_signal.store(0);
  for (std::size_t i = 0; i < sizeof kSignals / sizeof kSignals[0]; ++i) {
    sigaction(kSignals[i], nullptr, &g_previous[i]);
    if (g_previous[i].sa_handler == SIG_IGN) continue;  // ignored at start: stays so
    struct sigaction action {};
    action.sa_handler = on_stop_signal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESTART;  // reads and writes are not cut short by the request
    sigaction(kSignals[i], &action, nullptr);
  }
}

StopGuard::~StopGuard() {
  if (--g_guards > 0) return;
  for (std::size_t i = 0; i < sizeof kSignals / sizeof kSignals[0]; ++i)
    sigaction(kSignals[i], &g_previous[i], nullptr);
}

const std::atomic<bool>* stop_flag() { return &g_stop; }

int stop_signal() { return g_signal.load(); }

void end_by_stop_signal() {
  const int sig = stop_signal();
  if (sig == 0) return;
  std::fflush(stdout);
  std::fflush(stderr);
  struct sigaction action {};
  action.sa_handler = SIG_DFL;
  sigemptyset(&action.sa_mask);
  sigaction(sig, &action, nullptr);
  sigset_t only;
  sigemptyset(&only);
  sigaddset(&only, sig);
  pthread_sigmask(SIG_UNBLOCK, &only, nullptr);
  raise(sig);
}

int report_interrupted(const std::string& command) {
  const int sig = stop_signal();
  const char* name = sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : nullptr;
  std::fprintf(stderr, "hoifit %s: interrupted%s%s; nothing partial was written\n", command.c_str(),
               name != nullptr ? " by " : "", name != nullptr ? name : "");
  return 128 + (sig != 0 ? sig : SIGINT);
}

}  // namespace hoifit::app
