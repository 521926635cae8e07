// libFuzzer entry point for the jointstate.txt reader (parse_jointstate, video.hpp): any
// input must either parse into one finite value per non-blank line, each the number strtod
// reads from that line, or throw a clean hoifit::Error (fuzz_check.hpp); any other
// exception, crash or sanitizer report is a bug. Built and run by ctest when clang's
// libFuzzer is available (CMakeLists.txt, HOIFIT_FUZZ); all targets: scripts/fuzz.sh.
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_check.hpp"
#include "hoifit/error.hpp"
#include "hoifit/video.hpp"

namespace {

constexpr std::string_view kName = "fuzz/jointstate.txt";

bool blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// The non-blank lines of `text`, trimmed, as video.hpp defines them.
std::vector<std::string> value_lines(std::string_view text) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    while (!line.empty() && blank(line.front())) line.remove_prefix(1);
    while (!line.empty() && blank(line.back())) line.remove_suffix(1);
    if (!line.empty()) out.emplace_back(line);
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::vector<double> values;
  try {
    values = hoifit::parse_jointstate(text, kName);
  } catch (const hoifit::Error& e) {
    hoifit::fuzz::check_error(e, kName);
    return 0;
  }
  const std::vector<std::string> lines = value_lines(text);
  if (values.empty() || values.size() != lines.size()) std::abort();
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) std::abort();
    // The same number as the C library reads (a value below the smallest subnormal may
    // come out as 0 or as that subnormal, depending on rounding).
    errno = 0;
    char* end = nullptr;
    const double expected = std::strtod(lines[i].c_str(), &end);
    if (end != lines[i].c_str() + lines[i].size()) std::abort();
    const bool underflow = errno == ERANGE && std::abs(expected) < 1e-300;
    if (!(values[i] == expected || (underflow && std::abs(values[i]) < 1e-300))) std::abort();
  }
  return 0;
}
