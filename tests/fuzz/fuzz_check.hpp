// What every fuzz target asks of a refused input: the reader threw hoifit::Error of kind
// BadInput whose message is one line starting with the name the input was given under
// (issue 7: "a one-line error naming the file"). Anything else aborts, which libFuzzer
// reports as a crash and keeps the input.
#pragma once
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "hoifit/error.hpp"

namespace hoifit::fuzz {

inline void check_error(const Error& e, std::string_view name) {
  const std::string_view message = e.what();
  const char* problem = nullptr;
  if (e.kind() != ErrorKind::BadInput) {
    problem = "not BadInput";
  } else if (message.find_first_of("\n\r") != std::string_view::npos) {
    problem = "several lines";
  } else if (message.substr(0, name.size()) != name) {
    problem = "does not start with the input's name";
  }
  if (problem != nullptr) {
    std::fprintf(stderr, "fuzz: bad error message (%s): %.*s\n", problem, int(message.size()),
                 message.data());
    std::abort();
  }
}

}  // namespace hoifit::fuzz
