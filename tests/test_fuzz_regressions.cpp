// Regression inputs found by fuzzing (tests/fuzz/, scripts/fuzz.sh): each crash input is
// kept in its target's seed corpus as tests/fuzz/corpus/<target>/crash_<what> (so the
// fuzzers replay it too) and read here by the reader it broke, which must now refuse it
// with a one-line hoifit::Error (BadInput) naming the file. Every crash_* file in the corpus
// must have an entry below.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "hoifit/body.hpp"
#include "hoifit/config.hpp"
#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "io/partnet_urdf.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;

namespace {

using hoifit::test::throws_bad_input_with;

const fs::path kCorpus = fs::path(HOIFIT_SOURCE_DIR) / "tests" / "fuzz" / "corpus";

// A reader as the fuzz target calls it, given the input's path.
using Reader = std::function<void(const fs::path&)>;

void read_body(const fs::path& path) { hoifit::read_body_json(path); }
void read_config(const fs::path& path) { hoifit::read_config(path); }
void read_semantics(const fs::path& path) {
  hoifit::partnet::parse_semantics(hoifit::read_file(path), path.string());
}
void read_mobility_v2(const fs::path& path) {
  hoifit::partnet::parse_mobility_v2(hoifit::read_file(path), path.string());
}

struct Regression {
  const char* input;  // under tests/fuzz/corpus/
  Reader reader;
  std::vector<std::string_view> parts;  // of the message, besides the file's path
};

const std::vector<Regression>& regressions() {
  static const std::vector<Regression> all = {
      // nlohmann throws out_of_range (not parse_error) for a number beyond double; it
      // escaped the readers as a foreign exception.
      {"body_json/crash_number_overflow.json", read_body, {"not valid JSON", "number overflow"}},
      {"urdf/crash_mobility_number_overflow.json",
       read_mobility_v2,
       {"malformed JSON", "number overflow"}},
      // Positive finite heights whose ratio (the mesh-to-cm scale) is infinite.
      {"body_json/crash_scale_overflow.json",
       read_body,
       {"height_cm / reference_height is not a finite scale"}},
      // An unknown key holding a newline was echoed raw: a message of two lines.
      {"body_json/crash_key_newline.json", read_body, {R"(joints: unknown joint "nose\n")"}},
      // A link name with a carriage return (semantics.txt splits words at blanks and tabs
      // only) was echoed raw.
      {"urdf/crash_semantics_cr_in_name.txt",
       read_semantics,
       {":line 3: link '\\x0dlink_1' is listed twice"}},
      // The weights config: the same number overflow escaped parse_config; weight and
      // category names holding a newline were echoed raw.
      {"config/crash_number_overflow.json", read_config, {"not valid JSON", "number overflow"}},
      {"config/crash_weight_newline.json", read_config, {"weights: unknown weight 'mask\\x0a'"}},
      {"config/crash_category_newline.json",
       read_config,
       {"categories: unknown category 'oven\\x0d\\x0alaptop'"}},
  };
  return all;
}

}  // namespace

TEST(FuzzRegressions, EachInputIsRefusedCleanly) {
  for (const Regression& r : regressions()) {
    const fs::path path = kCorpus / r.input;
    ASSERT_TRUE(fs::is_regular_file(path)) << path;
    std::vector<std::string_view> parts = r.parts;
    const std::string name = path.string();
    parts.push_back(name);
    EXPECT_TRUE(throws_bad_input_with([&] { r.reader(path); }, parts)) << r.input;
    try {
      r.reader(path);
    } catch (const hoifit::Error& e) {
      EXPECT_EQ(std::string_view(e.what()).find('\r'), std::string_view::npos) << e.what();
      EXPECT_EQ(std::string_view(e.what()).rfind(name, 0), 0u) << e.what();
    }
  }
}

TEST(FuzzRegressions, EveryCrashInputHasATest) {
  std::set<std::string> listed;
  for (const Regression& r : regressions()) listed.insert(r.input);
  for (const fs::directory_entry& target : fs::directory_iterator(kCorpus)) {
    for (const fs::directory_entry& input : fs::directory_iterator(target.path())) {
      const std::string file = input.path().filename().string();
      if (file.rfind("crash_", 0) != 0) continue;
      const std::string relative = target.path().filename().string() + "/" + file;
      EXPECT_TRUE(listed.count(relative)) << relative << " has no entry in regressions()";
    }
  }
}
