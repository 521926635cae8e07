// result.json, schema "hoifit-result/1" (see result.hpp): the writer and the strict reader.
#include "hoifit/result.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <utility>

#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"

namespace hoifit {

namespace fs = std::filesystem;

namespace {

using Json = nlohmann::json;

// A result.json holds a few numbers per frame and per combination: a few MB at most.
constexpr std::uint64_t kMaxResultBytes = std::uint64_t{256} << 20;

// ---------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------

// A double as JSON: the number, or null when it is not finite (JSON has no NaN or Inf).
Json number(double value) { return std::isfinite(value) ? Json(value) : Json(nullptr); }

template <std::size_t N>
Json numbers(const std::array<double, N>& values) {
  Json out = Json::array();
  for (double v : values) out.push_back(number(v));
  return out;
}

Json numbers(const std::vector<double>& values) {
  Json out = Json::array();
  for (double v : values) out.push_back(number(v));
  return out;
}

Json combination_json(const CombinationResult& c) {
  Json terms = Json::object();
  for (const auto& [name, value] : c.terms) terms[name] = number(value);
  Json out = {{"cad_id", c.cad_id},
              {"part", c.part},
              {"hand", hand_name(c.hand)},
              {"contact_vertex", c.contact_vertex},
              {"selection_energy", c.selection_energy ? number(*c.selection_energy) : Json()},
              {"total_energy", number(c.total_energy)},
              {"terms", std::move(terms)},
              {"failed", c.failed}};
  if (c.failed) out["failure"] = c.failure;
  out["rescanned"] = c.rescanned;
  return out;
}

Json result_json(const fs::path& path, const FitResult& r) {
  Json settings;
  try {
    settings = Json::parse(r.settings_json);
  } catch (const Json::exception& e) {
    throw internal_error(path.string() + ": settings_json is not valid JSON (" + e.what() + ")");
  }
  if (!settings.is_object()) {
    throw internal_error(path.string() + ": settings_json is not a JSON object");
  }

  Json rotation = Json::array();
  for (const auto& row : r.rotation) rotation.push_back(numbers(row));

  Json human = Json::array();
  for (const auto& t : r.human_translation_cm) human.push_back(t ? numbers(*t) : Json());

  Json combinations = Json::array();
  for (const CombinationResult& c : r.combinations) combinations.push_back(combination_json(c));

  return {
      {"schema", kResultSchema},
      {"video", r.video},
      {"category", r.category},
      {"backend", r.backend},
      {"device", r.device},
      {"frames", r.frames},
      {"mask_size", r.mask_size},
      {"chosen",
       {{"cad_id", r.cad_id},
        {"part", r.part},
        {"hand", hand_name(r.hand)},
        {"contact_vertex", r.contact_vertex},
        {"energy", number(r.energy)}}},
      {"object",
       {{"rotation", std::move(rotation)},
        {"euler_xyz_rad", numbers(r.euler_xyz_rad)},
        {"translation_cm", numbers(r.translation_cm)},
        {"dimensions_cm", numbers(r.dimensions_cm)},
        {"scale", numbers(r.scale)}}},
      {"part_motion", numbers(r.part_motion)},
      {"motion_unit", r.motion_unit},
      {"interaction_frames", r.interaction_frames},
      {"window",
       {{"source", r.window_source},
        {"frames", r.interaction_frames},
        {"gt_frames", r.gt_window ? Json(*r.gt_window) : Json()}}},
      {"human", {{"translation_cm", std::move(human)}}},
      {"combinations", std::move(combinations)},
      {"energy_curve", numbers(r.energy_curve)},
      {"timing",
       {{"seconds", number(r.seconds)},
        {"iterations", r.iterations},
        {"combinations", r.combination_count},
        {"frames", r.frames},
        {"peak_rss_mb", number(r.peak_rss_mb)}}},
      {"settings", std::move(settings)},
  };
}

// ---------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------

// Reads values out of the parsed document; every error is "<path>: <problem>" and names
// the key by its dotted path ("object.rotation", "combinations[2].hand").
class Reader {
 public:
  explicit Reader(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void fail(const std::string& problem) const {
    throw bad_input(path_ + ": " + problem);
  }
  [[noreturn]] void fail_key(const std::string& key, const std::string& problem) const {
    fail("key '" + key + "' " + problem);
  }

  // The member `name` of `object` (whose own path is `parent`, "" for the document).
  const Json& member(const Json& object, const std::string& parent, const char* name) const {
    const auto it = object.find(name);
    if (it == object.end()) fail("missing key '" + join(parent, name) + "'");
    return *it;
  }

  static std::string join(const std::string& parent, const char* name) {
    return parent.empty() ? std::string(name) : parent + "." + name;
  }

  const Json& object(const Json& value, const std::string& key) const {
    if (!value.is_object()) fail_key(key, "must be an object, found " + type_of(value));
    return value;
  }

  std::string string(const Json& value, const std::string& key) const {
    if (!value.is_string()) fail_key(key, "must be a string, found " + type_of(value));
    return value.get<std::string>();
  }

  bool boolean(const Json& value, const std::string& key) const {
    if (!value.is_boolean()) fail_key(key, "must be true or false, found " + type_of(value));
    return value.get<bool>();
  }

  // A number, or null for a value that was not finite when written (read as NaN).
  double real(const Json& value, const std::string& key) const {
    if (value.is_null()) return std::numeric_limits<double>::quiet_NaN();
    if (!value.is_number()) fail_key(key, "must be a number or null, found " + type_of(value));
    return value.get<double>();  // finite: the parser refuses numbers beyond double's range
  }

  std::uint32_t uint32(const Json& value, const std::string& key) const {
    const bool integer =
        value.is_number_unsigned() || (value.is_number_integer() && value.get<std::int64_t>() >= 0);
    if (!integer || value.get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max()) {
      fail_key(key, "must be an unsigned integer (0 to 4294967295), found " + excerpt(value));
    }
    return static_cast<std::uint32_t>(value.get<std::uint64_t>());
  }

  template <std::size_t N>
  std::array<double, N> vec(const Json& value, const std::string& key) const {
    const auto bad = [&] {
      fail_key(key, "must be an array of " + std::to_string(N) + " numbers");
    };
    if (!value.is_array() || value.size() != N) bad();
    std::array<double, N> out{};
    for (std::size_t i = 0; i < N; ++i) {
      if (!value[i].is_number() && !value[i].is_null()) bad();
      out[i] = real(value[i], key);
    }
    return out;
  }

  std::vector<double> reals(const Json& value, const std::string& key) const {
    if (!value.is_array()) fail_key(key, "must be an array of numbers, found " + type_of(value));
    std::vector<double> out;
    out.reserve(value.size());
    for (std::size_t i = 0; i < value.size(); ++i) out.push_back(real(value[i], index(key, i)));
    return out;
  }

  // Frame indices, each below `frames`.
  std::vector<std::uint32_t> frame_list(const Json& value, const std::string& key,
                                        std::uint32_t frames) const {
    if (!value.is_array())
      fail_key(key, "must be an array of frame indices, found " + type_of(value));
    std::vector<std::uint32_t> out;
    out.reserve(value.size());
    for (std::size_t i = 0; i < value.size(); ++i) {
      const std::uint32_t t = uint32(value[i], index(key, i));
      if (t >= frames) {
        fail_key(index(key, i), "is frame " + std::to_string(t) + ", but there are " +
                                    std::to_string(frames) + " frames");
      }
      out.push_back(t);
    }
    return out;
  }

  // One of `choices` (listed in the message when it is not).
  std::string choice(const Json& value, const std::string& key,
                     std::initializer_list<const char*> choices) const {
    const std::string text = string(value, key);
    std::string listed;
    for (const char* c : choices) {
      if (text == c) return text;
      listed += std::string(listed.empty() ? "" : " or ") + "\"" + c + "\"";
    }
    fail_key(key, "must be " + listed + ", found " + quote_excerpt(text));
  }

  Hand hand(const Json& value, const std::string& key) const {
    return choice(value, key, {"left", "right"}) == "left" ? Hand::Left : Hand::Right;
  }

  void require_length(const std::string& key, std::size_t size, std::uint32_t frames) const {
    if (size != frames) {
      fail_key(key, "has " + std::to_string(size) + " values, expected one per frame (" +
                        std::to_string(frames) + ")");
    }
  }

  static std::string index(const std::string& key, std::size_t i) {
    return key + "[" + std::to_string(i) + "]";
  }
  static std::string type_of(const Json& value) { return value.type_name(); }
  static std::string excerpt(const Json& value) { return quote_excerpt(value.dump()); }

 private:
  std::string path_;
};

CombinationResult read_combination(const Reader& in, const Json& value, const std::string& key) {
  in.object(value, key);
  const auto get = [&](const char* name) -> const Json& { return in.member(value, key, name); };
  const auto sub = [&](const char* name) { return Reader::join(key, name); };
  CombinationResult c;
  c.cad_id = in.string(get("cad_id"), sub("cad_id"));
  c.part = in.uint32(get("part"), sub("part"));
  c.hand = in.hand(get("hand"), sub("hand"));
  c.contact_vertex = in.uint32(get("contact_vertex"), sub("contact_vertex"));
  const Json& selection = get("selection_energy");
  if (!selection.is_null()) c.selection_energy = in.real(selection, sub("selection_energy"));
  c.total_energy = in.real(get("total_energy"), sub("total_energy"));
  const Json& terms = in.object(get("terms"), sub("terms"));
  for (const auto& [name, term] : terms.items()) {
    c.terms[name] = in.real(term, sub("terms") + "." + name);
  }
  c.failed = in.boolean(get("failed"), sub("failed"));
  if (c.failed) {
    if (!value.contains("failure")) {
      in.fail("missing key '" + sub("failure") + "' (required when failed is true)");
    }
    c.failure = in.string(value["failure"], sub("failure"));
  }
  if (value.contains("rescanned")) c.rescanned = in.boolean(value["rescanned"], sub("rescanned"));
  return c;
}

FitResult parse_result(const Reader& in, const Json& doc) {
  if (!doc.is_object()) in.fail("expected a JSON object, found " + Reader::type_of(doc));
  const auto get = [&](const Json& object, const std::string& parent,
                       const char* name) -> const Json& { return in.member(object, parent, name); };

  const std::string schema = in.string(get(doc, "", "schema"), "schema");
  if (schema != kResultSchema) {
    in.fail("schema " + quote_excerpt(schema) + " is not \"" + kResultSchema + "\"");
  }

  FitResult r;
  r.video = in.string(get(doc, "", "video"), "video");
  r.category = in.string(get(doc, "", "category"), "category");
  r.backend = in.choice(get(doc, "", "backend"), "backend", {"cpu", "vulkan"});
  r.device = in.string(get(doc, "", "device"), "device");
  r.frames = in.uint32(get(doc, "", "frames"), "frames");
  r.mask_size = in.uint32(get(doc, "", "mask_size"), "mask_size");

  const Json& chosen = in.object(get(doc, "", "chosen"), "chosen");
  r.cad_id = in.string(get(chosen, "chosen", "cad_id"), "chosen.cad_id");
  r.part = in.uint32(get(chosen, "chosen", "part"), "chosen.part");
  r.hand = in.hand(get(chosen, "chosen", "hand"), "chosen.hand");
  r.contact_vertex = in.uint32(get(chosen, "chosen", "contact_vertex"), "chosen.contact_vertex");
  r.energy = in.real(get(chosen, "chosen", "energy"), "chosen.energy");

  const Json& object = in.object(get(doc, "", "object"), "object");
  const Json& rotation = get(object, "object", "rotation");
  const auto bad_rotation = [&] {
    in.fail_key("object.rotation", "must be a 3x3 array of numbers");
  };
  if (!rotation.is_array() || rotation.size() != 3) bad_rotation();
  for (std::size_t i = 0; i < 3; ++i) {
    const Json& row = rotation[i];
    if (!row.is_array() || row.size() != 3) bad_rotation();
    for (std::size_t j = 0; j < 3; ++j) {
      if (!row[j].is_number() && !row[j].is_null()) bad_rotation();
      r.rotation[i][j] = in.real(row[j], "object.rotation");
    }
  }
  r.euler_xyz_rad = in.vec<3>(get(object, "object", "euler_xyz_rad"), "object.euler_xyz_rad");
  r.translation_cm = in.vec<3>(get(object, "object", "translation_cm"), "object.translation_cm");
  r.dimensions_cm = in.vec<3>(get(object, "object", "dimensions_cm"), "object.dimensions_cm");
  r.scale = in.vec<3>(get(object, "object", "scale"), "object.scale");

  r.part_motion = in.reals(get(doc, "", "part_motion"), "part_motion");
  in.require_length("part_motion", r.part_motion.size(), r.frames);
  r.motion_unit = in.choice(get(doc, "", "motion_unit"), "motion_unit", {"deg", "cm"});
  r.interaction_frames =
      in.frame_list(get(doc, "", "interaction_frames"), "interaction_frames", r.frames);

  const Json& window = in.object(get(doc, "", "window"), "window");
  r.window_source = in.choice(get(window, "window", "source"), "window.source", {"auto", "gt"});
  // FitResult keeps one list: the window's frames are the interaction frames.
  if (in.frame_list(get(window, "window", "frames"), "window.frames", r.frames) !=
      r.interaction_frames) {
    in.fail_key("window.frames", "differs from 'interaction_frames'");
  }
  const Json& gt_frames = get(window, "window", "gt_frames");
  if (!gt_frames.is_null()) r.gt_window = in.frame_list(gt_frames, "window.gt_frames", r.frames);

  const Json& human = in.object(get(doc, "", "human"), "human");
  const Json& human_t = get(human, "human", "translation_cm");
  if (!human_t.is_array()) {
    in.fail_key("human.translation_cm", "must be an array, found " + Reader::type_of(human_t));
  }
  in.require_length("human.translation_cm", human_t.size(), r.frames);
  for (std::size_t t = 0; t < human_t.size(); ++t) {
    if (human_t[t].is_null()) {
      r.human_translation_cm.emplace_back();
    } else {
      r.human_translation_cm.emplace_back(
          in.vec<3>(human_t[t], Reader::index("human.translation_cm", t)));
    }
  }

  const Json& combinations = get(doc, "", "combinations");
  if (!combinations.is_array()) {
    in.fail_key("combinations", "must be an array, found " + Reader::type_of(combinations));
  }
  for (std::size_t i = 0; i < combinations.size(); ++i) {
    r.combinations.push_back(
        read_combination(in, combinations[i], Reader::index("combinations", i)));
  }

  r.energy_curve = in.reals(get(doc, "", "energy_curve"), "energy_curve");

  const Json& timing = in.object(get(doc, "", "timing"), "timing");
  r.seconds = in.real(get(timing, "timing", "seconds"), "timing.seconds");
  r.iterations = in.uint32(get(timing, "timing", "iterations"), "timing.iterations");
  r.combination_count = in.uint32(get(timing, "timing", "combinations"), "timing.combinations");
  const std::uint32_t timing_frames = in.uint32(get(timing, "timing", "frames"), "timing.frames");
  if (timing_frames != r.frames) {
    in.fail_key("timing.frames", "is " + std::to_string(timing_frames) + ", but 'frames' is " +
                                     std::to_string(r.frames));
  }
  r.peak_rss_mb = in.real(get(timing, "timing", "peak_rss_mb"), "timing.peak_rss_mb");

  r.settings_json = in.object(get(doc, "", "settings"), "settings").dump();
  return r;
}

}  // namespace

const char* hand_name(Hand hand) { return hand == Hand::Left ? "left" : "right"; }

void write_result(const fs::path& path, const FitResult& result) {
  const Json doc = result_json(path, result);
  // What is written must read back: the reader's checks (enumerations, one value per frame,
  // frame indices in range) run before anything is written, and a failure is a bug of the
  // caller, not bad input.
  try {
    parse_result(Reader(path.string()), doc);
  } catch (const Error& e) {
    throw internal_error(std::string(e.what()) + " (result not written)");
  }
  write_json_atomic(path, doc);
}

FitResult parse_result_text(std::string_view text, const std::string& name) {
  const Reader in(name);
  Json doc;
  try {
    doc = Json::parse(text);
  } catch (const Json::exception& e) {
    // e.what() is "[json.exception.parse_error.101] parse error at line 1, column 2: ..."
    std::string what = e.what();
    if (const std::size_t bracket = what.find("] ");
        what.starts_with('[') && bracket != std::string::npos) {
      what.erase(0, bracket + 2);
    }
    in.fail("invalid JSON (" + what + ")");
  }
  return parse_result(in, doc);
}

FitResult read_result(const fs::path& path) {
  return parse_result_text(read_file(path, kMaxResultBytes), path.string());
}

std::optional<ModelMargin> model_margin(const FitResult& result) {
  // Results from before settings.selection was written chose by the selection energy with
  // the size term; its terms are not all in the file, so no margin for them.
  const auto settings = flat_settings(result.settings_json);
  if (!settings) return std::nullopt;
  const auto selection = settings->find("selection");
  if (selection == settings->end()) return std::nullopt;
  const bool by_mask = selection->second == "\"model-by-mask\"";
  std::map<std::string, double> best;  // per model, the least value
  for (const CombinationResult& c : result.combinations) {
    if (c.failed) continue;
    double value = std::numeric_limits<double>::quiet_NaN();
    if (by_mask) {
      if (const auto it = c.terms.find("mask"); it != c.terms.end()) value = it->second;
    } else if (c.selection_energy) {
      value = *c.selection_energy;
    }
    if (!std::isfinite(value)) continue;
    const auto [it, added] = best.emplace(c.cad_id, value);
    if (!added) it->second = std::min(it->second, value);
  }
  const auto chosen = best.find(result.cad_id);
  if (chosen == best.end() || !(chosen->second > 0)) return std::nullopt;
  std::optional<ModelMargin> out;
  for (const auto& [id, value] : best) {
    if (id == result.cad_id || (out && value >= out->next)) continue;
    out = ModelMargin{by_mask ? "lowest mask term" : "selection energy", chosen->second, value, id};
  }
  if (out && !(out->next > 0)) return std::nullopt;
  return out;
}

namespace {

// A settings value as text, a float with an integral value written as the integer (80.0 and
// 80 are one setting; a hand-edited or another writer's file may have either).
std::string setting_text(Json value) {
  const auto normalise = [](auto& self, Json& v) -> void {
    if (v.is_number_float()) {
      const double d = v.get<double>();
      if (std::isfinite(d) && std::floor(d) == d && std::abs(d) < 9007199254740992.0)
        v = static_cast<std::int64_t>(d);
    } else if (v.is_structured()) {
      for (Json& item : v) self(self, item);
    }
  };
  normalise(normalise, value);
  return value.dump();
}

}  // namespace

std::optional<std::map<std::string, std::string>> flat_settings(const std::string& settings_json) {
  const Json settings = Json::parse(settings_json, nullptr, false);
  if (!settings.is_object()) return std::nullopt;
  std::map<std::string, std::string> flat;
  for (const auto& [key, value] : settings.items()) {
    if (value.is_object()) {
      for (const auto& [inner, x] : value.items()) flat[key + "." + inner] = setting_text(x);
    } else {
      flat[key] = setting_text(value);
    }
  }
  return flat;
}

}  // namespace hoifit
