// result.json (result.hpp): the writer and the strict reader.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "hoifit/result.hpp"
#include "test_util.hpp"

namespace hoifit {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using TempDir = test::TaggedTempDir<"hoifit_result">;
using test::throws_bad_input_with;

// A result with every field set to something other than its default.
FitResult sample_result() {
  FitResult r;
  r.video = "b001-0001";
  r.category = "dishwasher";
  r.backend = "vulkan";
  r.device = "llvmpipe (LLVM 15.0.6, 256 bits)";
  r.frames = 3;
  r.mask_size = 256;
  r.cad_id = "10797";
  r.part = 1;
  r.hand = Hand::Right;
  r.contact_vertex = 123;
  r.energy = 0.125;
  r.rotation = {{{0.0, -1.0, 0.0}, {1.0, 0.0, 0.0}, {0.0, 0.0, 1.0}}};
  r.euler_xyz_rad = {0.0, 0.0, 1.5707963267948966};
  r.translation_cm = {1.5, -20.25, 250.0};
  r.dimensions_cm = {60.0, 85.5, 58.0};
  r.scale = {60.0, 85.5, 58.0};
  r.part_motion = {0.0, 12.5, 45.0};
  r.motion_unit = "deg";
  r.interaction_frames = {1, 2};
  r.window_source = "gt";
  r.gt_window = std::vector<uint32_t>{1, 2};
  r.human_translation_cm = {std::nullopt, std::array<double, 3>{1.0, 2.0, 300.0},
                            std::array<double, 3>{1.5, 2.5, 301.0}};
  CombinationResult best;
  best.cad_id = "10797";
  best.part = 1;
  best.hand = Hand::Right;
  best.contact_vertex = 123;
  best.selection_energy = 0.125;
  best.total_energy = 0.5;
  best.terms = {{"mask", 0.1}, {"contact", 0.025}};
  best.rescanned = true;
  CombinationResult failed;
  failed.cad_id = "11700";
  failed.part = 0;
  failed.hand = Hand::Left;
  failed.contact_vertex = 7;
  failed.total_energy = std::numeric_limits<double>::quiet_NaN();
  failed.failed = true;
  failed.failure = "diverged at iteration 12";
  r.combinations = {best, failed};
  r.energy_curve = {1.0, 0.5, 0.125};
  r.seconds = 12.5;
  r.peak_rss_mb = 512.0;
  r.iterations = 200;
  r.combination_count = 2;
  r.settings_json = R"({"iterations":200,"lr":0.05,"weights":{"mask":1.0}})";
  return r;
}

Json read_json(const fs::path& path) { return Json::parse(read_file(path)); }

void write_json(const fs::path& path, const Json& doc) { test::write_text(path, doc.dump(2)); }

TEST(Result, HandNames) {
  EXPECT_STREQ(hand_name(Hand::Left), "left");
  EXPECT_STREQ(hand_name(Hand::Right), "right");
}

TEST(Result, RoundTripKeepsEveryField) {
  TempDir dir;
  const fs::path path = dir.path() / "result.json";
  const FitResult a = sample_result();
  write_result(path, a);
  const FitResult b = read_result(path);

  EXPECT_EQ(b.video, a.video);
  EXPECT_EQ(b.category, a.category);
  EXPECT_EQ(b.backend, a.backend);
  EXPECT_EQ(b.device, a.device);
  EXPECT_EQ(b.frames, a.frames);
  EXPECT_EQ(b.mask_size, a.mask_size);
  EXPECT_EQ(b.cad_id, a.cad_id);
  EXPECT_EQ(b.part, a.part);
  EXPECT_EQ(b.hand, a.hand);
  EXPECT_EQ(b.contact_vertex, a.contact_vertex);
  EXPECT_EQ(b.energy, a.energy);
  EXPECT_EQ(b.rotation, a.rotation);
  EXPECT_EQ(b.euler_xyz_rad, a.euler_xyz_rad);
  EXPECT_EQ(b.translation_cm, a.translation_cm);
  EXPECT_EQ(b.dimensions_cm, a.dimensions_cm);
  EXPECT_EQ(b.scale, a.scale);
  EXPECT_EQ(b.part_motion, a.part_motion);
  EXPECT_EQ(b.motion_unit, a.motion_unit);
  EXPECT_EQ(b.interaction_frames, a.interaction_frames);
  EXPECT_EQ(b.window_source, a.window_source);
  EXPECT_EQ(b.gt_window, a.gt_window);
  EXPECT_EQ(b.human_translation_cm, a.human_translation_cm);
  ASSERT_EQ(b.combinations.size(), 2u);
  EXPECT_EQ(b.combinations[0].cad_id, "10797");
  EXPECT_EQ(b.combinations[0].part, 1u);
  EXPECT_EQ(b.combinations[0].hand, Hand::Right);
  EXPECT_EQ(b.combinations[0].contact_vertex, 123u);
  EXPECT_EQ(b.combinations[0].selection_energy, 0.125);
  EXPECT_EQ(b.combinations[0].total_energy, 0.5);
  EXPECT_EQ(b.combinations[0].terms, a.combinations[0].terms);
  EXPECT_FALSE(b.combinations[0].failed);
  EXPECT_TRUE(b.combinations[0].rescanned);
  EXPECT_FALSE(b.combinations[1].rescanned);
  EXPECT_EQ(b.combinations[1].hand, Hand::Left);
  EXPECT_FALSE(b.combinations[1].selection_energy.has_value());
  EXPECT_TRUE(std::isnan(b.combinations[1].total_energy));
  EXPECT_TRUE(b.combinations[1].failed);
  EXPECT_EQ(b.combinations[1].failure, a.combinations[1].failure);
  EXPECT_EQ(b.energy_curve, a.energy_curve);
  EXPECT_EQ(b.seconds, a.seconds);
  EXPECT_EQ(b.peak_rss_mb, a.peak_rss_mb);
  EXPECT_EQ(b.iterations, a.iterations);
  EXPECT_EQ(b.combination_count, a.combination_count);
  EXPECT_EQ(Json::parse(b.settings_json), Json::parse(a.settings_json));

  // The file follows the schema in result.hpp.
  const Json doc = read_json(path);
  EXPECT_EQ(doc["schema"], "hoifit-result/1");
  EXPECT_EQ(doc["chosen"]["hand"], "right");
  EXPECT_EQ(doc["window"]["frames"], doc["interaction_frames"]);
  EXPECT_EQ(doc["timing"]["frames"], 3);
  EXPECT_EQ(doc["timing"]["combinations"], 2);
  EXPECT_EQ(doc["settings"]["weights"]["mask"], 1.0);
  EXPECT_TRUE(doc["human"]["translation_cm"][0].is_null());
  EXPECT_FALSE(doc["combinations"][0].contains("failure"));

  // Writing what was read gives the same bytes.
  const fs::path again = dir.path() / "again.json";
  write_result(again, b);
  EXPECT_EQ(read_file(again), read_file(path));
}

TEST(Result, DefaultResultRoundTrips) {
  TempDir dir;
  FitResult a;
  a.backend = "cpu";
  a.motion_unit = "cm";
  a.window_source = "auto";
  write_result(dir.path() / "r.json", a);
  const FitResult b = read_result(dir.path() / "r.json");
  EXPECT_EQ(b.frames, 0u);
  EXPECT_FALSE(b.gt_window.has_value());
  EXPECT_TRUE(b.combinations.empty());
  EXPECT_EQ(b.settings_json, "{}");
}

TEST(Result, NonFiniteNumbersAreWrittenAsNull) {
  TempDir dir;
  const fs::path path = dir.path() / "result.json";
  FitResult a = sample_result();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  a.energy = nan;
  a.rotation[1][2] = inf;
  a.translation_cm[0] = -inf;
  a.part_motion[1] = nan;
  a.energy_curve.back() = inf;
  a.combinations[0].terms["mask"] = nan;
  a.combinations[0].selection_energy = nan;
  write_result(path, a);

  const std::string text = read_file(path);
  EXPECT_EQ(text.find("NaN"), std::string::npos);
  EXPECT_EQ(text.find("nan"), std::string::npos);
  EXPECT_EQ(text.find("Infinity"), std::string::npos);
  const Json doc = Json::parse(text);
  EXPECT_TRUE(doc["chosen"]["energy"].is_null());
  EXPECT_TRUE(doc["object"]["rotation"][1][2].is_null());
  EXPECT_TRUE(doc["object"]["translation_cm"][0].is_null());
  EXPECT_TRUE(doc["part_motion"][1].is_null());
  EXPECT_TRUE(doc["energy_curve"][2].is_null());
  EXPECT_TRUE(doc["combinations"][0]["terms"]["mask"].is_null());
  EXPECT_TRUE(doc["combinations"][0]["selection_energy"].is_null());

  // null reads back as NaN (and a null selection energy as none).
  const FitResult b = read_result(path);
  EXPECT_TRUE(std::isnan(b.energy));
  EXPECT_TRUE(std::isnan(b.rotation[1][2]));
  EXPECT_TRUE(std::isnan(b.translation_cm[0]));
  EXPECT_TRUE(std::isnan(b.part_motion[1]));
  EXPECT_EQ(b.part_motion[2], 45.0);
  EXPECT_TRUE(std::isnan(b.energy_curve[2]));
  EXPECT_TRUE(std::isnan(b.combinations[0].terms.at("mask")));
  EXPECT_FALSE(b.combinations[0].selection_energy.has_value());
}

TEST(Result, BadSettingsJsonIsAnInternalError) {
  TempDir dir;
  FitResult a = sample_result();
  a.settings_json = "[1, 2]";
  EXPECT_TRUE(test::throws_with([&] { write_result(dir.path() / "r.json", a); },
                                {"r.json", "settings_json is not a JSON object"}));
  a.settings_json = "{";
  EXPECT_TRUE(test::throws_with([&] { write_result(dir.path() / "r.json", a); },
                                {"r.json", "settings_json is not valid JSON"}));
  EXPECT_FALSE(fs::exists(dir.path() / "r.json"));
}

// The model choice's margin: by each model's lowest mask term (model-by-mask, the default,
// also when the settings lack "selection"), else by the best selection energy; failed
// combinations and the chosen model's own other combinations do not count.
TEST(Result, ModelMargin) {
  FitResult r;
  r.cad_id = "2003";
  auto combo = [](const std::string& id, double mask, double selection, bool failed = false) {
    CombinationResult c;
    c.cad_id = id;
    c.terms["mask"] = mask;
    c.selection_energy = selection;
    c.failed = failed;
    if (failed) c.failure = "non-finite energy";
    return c;
  };
  r.combinations = {combo("2003", 0.040, 0.070), combo("2003", 0.030, 0.090),
                    combo("2001", 0.0306, 0.060), combo("2002", 0.050, 0.065),
                    combo("2002", 0.001, 0.001, true)};
  r.settings_json = R"({"selection": "model-by-mask"})";
  auto m = model_margin(r);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->by, "lowest mask term");
  EXPECT_DOUBLE_EQ(m->chosen, 0.030);
  EXPECT_EQ(m->next_cad_id, "2001");
  EXPECT_DOUBLE_EQ(m->next, 0.0306);
  EXPECT_NEAR(m->relative(), 0.02, 1e-12);
  r.combinations[2].terms["mask"] = 0.0303;  // +1 %
  EXPECT_TRUE(model_margin(r)->close());
  r.combinations[2].terms["mask"] = 0.0;  // a zero mask term: no margin to speak of
  EXPECT_FALSE(model_margin(r).has_value());
  r.combinations[2].terms["mask"] = 0.0306;
  r.settings_json = "{}";  // older results, which chose by a sum not all in the file
  EXPECT_FALSE(model_margin(r).has_value());
  r.settings_json = R"({"selection": "reference"})";
  m = model_margin(r);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->by, "selection energy");
  EXPECT_DOUBLE_EQ(m->chosen, 0.070);
  EXPECT_DOUBLE_EQ(m->next, 0.060);  // another model lower: a negative margin
  EXPECT_LT(m->relative(), 0.0);
  EXPECT_FALSE(m->close());  // not a close call: the chosen model is not the lowest
  r.combinations.erase(r.combinations.begin() + 2, r.combinations.begin() + 4);
  EXPECT_FALSE(model_margin(r).has_value());  // the other model's only combination failed
}

// Settings are flattened one level, values as compact JSON; not an object: nullopt.
TEST(Result, FlatSettings) {
  const auto flat =
      flat_settings(R"({"iterations": 200, "weights": {"facing": 0.5, "mask": 80}, "init": "auto",)"
                    R"( "sigma_anneal_iterations": [0, 150], "only_model": null, "empty": {}})");
  ASSERT_TRUE(flat.has_value());
  const std::map<std::string, std::string> expected = {{"iterations", "200"},
                                                       {"weights.facing", "0.5"},
                                                       {"weights.mask", "80"},
                                                       {"init", "\"auto\""},
                                                       {"sigma_anneal_iterations", "[0,150]"},
                                                       {"only_model", "null"}};
  EXPECT_EQ(*flat, expected);
  // 80.0 and 80 are one setting, also inside arrays; 0.5 stays 0.5.
  EXPECT_EQ(
      *flat_settings(R"({"w": {"mask": 80.0}, "a": [0.0, 150.0, 0.5], "x": -2.0})"),
      (std::map<std::string, std::string>{{"w.mask", "80"}, {"a", "[0,150,0.5]"}, {"x", "-2"}}));
  EXPECT_FALSE(flat_settings("[1, 2]").has_value());
  EXPECT_FALSE(flat_settings("{").has_value());
  EXPECT_FALSE(flat_settings("").has_value());
  EXPECT_EQ(flat_settings("{}")->size(), 0u);
}

TEST(Result, WriterRefusesWhatTheReaderWouldRefuse) {
  TempDir dir;
  const fs::path path = dir.path() / "r.json";
  FitResult a = sample_result();
  a.part_motion.pop_back();
  EXPECT_TRUE(test::throws_with([&] { write_result(path, a); },
                                {"r.json", "key 'part_motion' has 2 values", "not written"}));
  a = sample_result();
  a.motion_unit = "rad";
  EXPECT_TRUE(test::throws_with([&] { write_result(path, a); }, {"key 'motion_unit'"}));
  a = sample_result();
  a.interaction_frames = {5};
  EXPECT_TRUE(test::throws_with([&] { write_result(path, a); }, {"interaction_frames[0]"}));
  EXPECT_FALSE(fs::exists(path));
  try {
    write_result(path, a);
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Internal);
  }
}

class ResultFile : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = dir_.path() / "result.json";
    write_result(path_, sample_result());
    doc_ = read_json(path_);
  }
  // Writes the (edited) document and expects read_result to fail naming the file and parts.
  testing::AssertionResult fails_with(std::vector<std::string_view> parts) {
    write_json(path_, doc_);
    const std::string path_text = path_.string();
    parts.insert(parts.begin(), path_text);
    return throws_bad_input_with([&] { read_result(path_); }, parts);
  }

  TempDir dir_;
  fs::path path_;
  Json doc_;
};

TEST_F(ResultFile, MissingKeys) {
  Json original = doc_;
  doc_.erase("frames");
  EXPECT_TRUE(fails_with({"missing key 'frames'"}));
  doc_ = original;
  doc_["object"].erase("rotation");
  EXPECT_TRUE(fails_with({"missing key 'object.rotation'"}));
  doc_ = original;
  doc_["chosen"].erase("cad_id");
  EXPECT_TRUE(fails_with({"missing key 'chosen.cad_id'"}));
  doc_ = original;
  doc_["combinations"][1].erase("hand");
  EXPECT_TRUE(fails_with({"missing key 'combinations[1].hand'"}));
  doc_ = original;
  doc_["combinations"][1].erase("failure");
  EXPECT_TRUE(fails_with({"missing key 'combinations[1].failure'", "failed is true"}));
  doc_ = original;
  // Files written before the motion rescan have no "rescanned": read as false.
  doc_["combinations"][0].erase("rescanned");
  write_json(path_, doc_);
  EXPECT_FALSE(read_result(path_).combinations[0].rescanned);
  doc_ = original;
  doc_["timing"].erase("peak_rss_mb");
  EXPECT_TRUE(fails_with({"missing key 'timing.peak_rss_mb'"}));
  doc_ = original;
  doc_["window"].erase("gt_frames");
  EXPECT_TRUE(fails_with({"missing key 'window.gt_frames'"}));
  doc_ = original;
  doc_.erase("settings");
  EXPECT_TRUE(fails_with({"missing key 'settings'"}));
}

TEST_F(ResultFile, WrongTypesAndLengths) {
  Json original = doc_;
  doc_["object"]["rotation"][2] = Json::array({1, 2});
  EXPECT_TRUE(fails_with({"key 'object.rotation' must be a 3x3 array of numbers"}));
  doc_ = original;
  doc_["object"]["rotation"][0][0] = "1";
  EXPECT_TRUE(fails_with({"key 'object.rotation' must be a 3x3 array of numbers"}));
  doc_ = original;
  doc_["object"]["translation_cm"] = Json::array({1, 2});
  EXPECT_TRUE(fails_with({"key 'object.translation_cm' must be an array of 3 numbers"}));
  doc_ = original;
  doc_["frames"] = "3";
  EXPECT_TRUE(fails_with({"key 'frames' must be an unsigned integer", "'\"3\"'"}));
  doc_ = original;
  doc_["frames"] = -1;
  EXPECT_TRUE(fails_with({"key 'frames' must be an unsigned integer"}));
  doc_ = original;
  doc_["chosen"]["part"] = 1.5;
  EXPECT_TRUE(fails_with({"key 'chosen.part' must be an unsigned integer"}));
  doc_ = original;
  doc_["mask_size"] = 4294967296;
  EXPECT_TRUE(fails_with({"key 'mask_size' must be an unsigned integer"}));
  doc_ = original;
  doc_["video"] = 17;
  EXPECT_TRUE(fails_with({"key 'video' must be a string, found number"}));
  doc_ = original;
  doc_["chosen"]["hand"] = "both";
  EXPECT_TRUE(fails_with({"key 'chosen.hand' must be \"left\" or \"right\"", "'both'"}));
  doc_ = original;
  doc_["motion_unit"] = "rad";
  EXPECT_TRUE(fails_with({"key 'motion_unit' must be \"deg\" or \"cm\""}));
  doc_ = original;
  doc_["backend"] = "cuda";
  EXPECT_TRUE(fails_with({"key 'backend' must be \"cpu\" or \"vulkan\""}));
  doc_ = original;
  doc_["part_motion"] = Json::array({1, 2});
  EXPECT_TRUE(fails_with({"key 'part_motion' has 2 values, expected one per frame (3)"}));
  doc_ = original;
  doc_["part_motion"][1] = true;
  EXPECT_TRUE(fails_with({"key 'part_motion[1]' must be a number or null, found boolean"}));
  doc_ = original;
  doc_["interaction_frames"] = Json::array({1, 3});
  EXPECT_TRUE(fails_with({"key 'interaction_frames[1]' is frame 3, but there are 3 frames"}));
  doc_ = original;
  doc_["window"]["frames"] = Json::array({1});
  EXPECT_TRUE(fails_with({"key 'window.frames' differs from 'interaction_frames'"}));
  doc_ = original;
  doc_["human"]["translation_cm"].erase(0);
  EXPECT_TRUE(fails_with({"key 'human.translation_cm' has 2 values"}));
  doc_ = original;
  doc_["human"]["translation_cm"][1] = Json::array({1, 2, "x"});
  EXPECT_TRUE(fails_with({"key 'human.translation_cm[1]' must be an array of 3 numbers"}));
  doc_ = original;
  doc_["combinations"] = Json::object();
  EXPECT_TRUE(fails_with({"key 'combinations' must be an array, found object"}));
  doc_ = original;
  doc_["combinations"][0]["terms"]["mask"] = "low";
  EXPECT_TRUE(fails_with({"key 'combinations[0].terms.mask' must be a number or null"}));
  doc_ = original;
  doc_["combinations"][0]["failed"] = 0;
  EXPECT_TRUE(fails_with({"key 'combinations[0].failed' must be true or false"}));
  doc_ = original;
  doc_["combinations"][0]["rescanned"] = "yes";
  EXPECT_TRUE(fails_with({"key 'combinations[0].rescanned' must be true or false"}));
  doc_ = original;
  doc_["timing"]["frames"] = 4;
  EXPECT_TRUE(fails_with({"key 'timing.frames' is 4, but 'frames' is 3"}));
  doc_ = original;
  doc_["settings"] = "iterations=200";
  EXPECT_TRUE(fails_with({"key 'settings' must be an object, found string"}));
  doc_ = original;
  doc_["object"] = Json::array();
  EXPECT_TRUE(fails_with({"key 'object' must be an object, found array"}));
}

TEST_F(ResultFile, WrongSchema) {
  doc_["schema"] = "hoifit-result/2";
  EXPECT_TRUE(fails_with({"schema 'hoifit-result/2' is not \"hoifit-result/1\""}));
  doc_.erase("schema");
  EXPECT_TRUE(fails_with({"missing key 'schema'"}));
  doc_ = Json::array({1, 2, 3});
  EXPECT_TRUE(fails_with({"expected a JSON object, found array"}));
}

TEST_F(ResultFile, CorruptOrMissingFile) {
  const std::string text = read_file(path_);
  test::write_text(path_, text.substr(0, text.size() / 2));
  EXPECT_TRUE(throws_bad_input_with([&] { read_result(path_); },
                                    {path_.string(), "invalid JSON (parse error"}));
  test::write_text(path_, "{\"schema\": NaN}");
  EXPECT_TRUE(throws_bad_input_with([&] { read_result(path_); }, {"invalid JSON"}));
  test::write_text(path_, "");
  EXPECT_TRUE(throws_bad_input_with([&] { read_result(path_); }, {"invalid JSON"}));
  fs::remove(path_);
  EXPECT_TRUE(throws_bad_input_with([&] { read_result(path_); }, {path_.string(), "no such file"}));
}

}  // namespace
}  // namespace hoifit
