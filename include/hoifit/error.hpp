// hoifit: errors. Every failure the user can cause or meet (bad input, no Vulkan device,
// out of memory, device lost) is thrown as hoifit::Error with a message that names the
// file or resource and the problem; the CLI prints it on one line and exits with a status
// of the error's kind.
#pragma once
#include <stdexcept>
#include <string>

namespace hoifit {

enum class ErrorKind {
  BadInput = 2,     // malformed or missing input file, option out of range (exit status 2)
  Internal = 1,     // a bug or an unexpected system failure (exit status 1)
  NoDevice = 3,     // no Vulkan driver or no suitable device
  OutOfMemory = 4,  // host or device memory exhausted
  DeviceLost = 5,   // the Vulkan device was lost during work
  // Stopped on request (SIGINT or SIGTERM, through a stop flag the caller set): nothing
  // partial was written. The CLI exits with 128 + the signal's number (130, 143).
  Interrupted = 130,
};

class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  ErrorKind kind() const { return kind_; }
  int exit_status() const { return static_cast<int>(kind_); }

 private:
  ErrorKind kind_;
};

inline Error bad_input(const std::string& what) { return Error(ErrorKind::BadInput, what); }
inline Error internal_error(const std::string& what) { return Error(ErrorKind::Internal, what); }
inline Error interrupted_error() { return Error(ErrorKind::Interrupted, "interrupted"); }

}  // namespace hoifit
