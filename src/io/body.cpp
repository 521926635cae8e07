// The body layout: SMPL/SPIN defaults and their body.json overrides.
#include "hoifit/body.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"

namespace hoifit {

namespace {

constexpr std::uint64_t kMaxBodyJsonBytes = 1 << 20;

using nlohmann::json;

// A key of the file as messages show it: a JSON string ("nose"), so that one holding a
// newline or a control character ("\n") still gives a one-line message.
std::string key_text(const std::string& key) {
  return json(key).dump(-1, ' ', false, json::error_handler_t::replace);
}

class BodyJsonParser {
 public:
  explicit BodyJsonParser(std::string_view name) : name_(name) {}

  BodyLayout parse(std::string_view text) {
    json root;
    try {
      root = json::parse(text);
    } catch (const json::exception& e) {  // parse_error, or out_of_range for 1e999
      fail(std::string("not valid JSON (") + e.what() + ")");
    }
    if (!root.is_object()) fail("expected a JSON object at the top level");

    BodyLayout layout;
    layout.source = name_;
    for (const auto& [key, value] : root.items()) {
      if (key == "vertex_count") {
        layout.vertex_count = index(value, key);
      } else if (key == "joint_count") {
        layout.joint_count = index(value, key);
      } else if (key == "palms") {
        parse_palms(value, layout);
      } else if (key == "joints") {
        parse_joints(value, layout.joints);
      } else if (key == "reference_height") {
        layout.reference_height = number(value, key);
      } else if (key == "height_cm") {
        layout.height_cm = number(value, key);
      } else {
        fail("unknown key " + key_text(key) +
             " (expected vertex_count, joint_count, palms, joints, reference_height, "
             "height_cm)");
      }
    }
    validate_body_layout(layout, name_);
    return layout;
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const {
    throw bad_input(name_ + ": " + problem);
  }

  // A non-negative integer that fits uint32 (counts and indices alike).
  std::uint32_t index(const json& value, const std::string& key) const {
    // nlohmann stores every non-negative JSON integer as unsigned, negative ones as signed.
    if (!value.is_number_unsigned() ||
        value.get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max()) {
      fail(key + ": expected a non-negative integer, found " + value.dump());
    }
    return value.get<std::uint32_t>();
  }

  double number(const json& value, const std::string& key) const {
    if (!value.is_number()) fail(key + ": expected a number, found " + value.dump());
    return value.get<double>();
  }

  void parse_palms(const json& value, BodyLayout& layout) const {
    if (!value.is_object()) fail("palms: expected an object {\"left\": i, \"right\": j}");
    for (const auto& [key, index_value] : value.items()) {
      if (key == "left") {
        layout.left_palm = index(index_value, "palms.left");
      } else if (key == "right") {
        layout.right_palm = index(index_value, "palms.right");
      } else {
        fail("palms: unknown key " + key_text(key) + " (expected left, right)");
      }
    }
  }

  void parse_joints(const json& value, BodyJoints& joints) const {
    if (!value.is_object()) fail("joints: expected an object of joint name -> index");
    for (const auto& [key, index_value] : value.items()) {
      bool known = false;
      for (const BodyJointField& field : kBodyJointFields) {
        if (key == field.name) {
          joints.*field.member = index(index_value, "joints." + key);
          known = true;
        }
      }
      if (!known) {
        std::string names;
        for (const BodyJointField& field : kBodyJointFields) {
          names += (names.empty() ? "" : ", ") + std::string(field.name);
        }
        fail("joints: unknown joint " + key_text(key) + " (expected one of " + names + ")");
      }
    }
  }

  std::string name_;
};

}  // namespace

void validate_body_layout(const BodyLayout& layout, std::string_view name) {
  const std::string prefix = std::string(name) + ": ";
  if (layout.vertex_count == 0) throw bad_input(prefix + "vertex_count must be positive");
  if (layout.joint_count == 0) throw bad_input(prefix + "joint_count must be positive");
  auto check_vertex = [&](std::uint32_t v, const char* what) {
    if (v >= layout.vertex_count) {
      throw bad_input(prefix + what + " " + std::to_string(v) + " is not a vertex (vertex_count " +
                      std::to_string(layout.vertex_count) + ")");
    }
  };
  check_vertex(layout.left_palm, "palms.left");
  check_vertex(layout.right_palm, "palms.right");
  for (const BodyJointField& field : kBodyJointFields) {
    const std::uint32_t j = layout.joints.*field.member;
    if (j >= layout.joint_count) {
      throw bad_input(prefix + "joints." + std::string(field.name) + " " + std::to_string(j) +
                      " is not a joint (joint_count " + std::to_string(layout.joint_count) + ")");
    }
  }
  auto check_height = [&](double h, const char* what) {
    if (!std::isfinite(h) || h <= 0) {
      char text[32];
      std::snprintf(text, sizeof text, "%g", h);
      throw bad_input(prefix + what + " must be a positive finite number, found " + text);
    }
  };
  check_height(layout.reference_height, "reference_height");
  check_height(layout.height_cm, "height_cm");
  // Both finite and positive, yet their ratio may overflow (1e300 / 1e-300).
  if (!std::isfinite(layout.scale_to_cm())) {
    throw bad_input(prefix + "height_cm / reference_height is not a finite scale");
  }
}

BodyLayout parse_body_json(std::string_view text, std::string_view name) {
  return BodyJsonParser(name).parse(text);
}

BodyLayout read_body_json(const std::filesystem::path& path) {
  return parse_body_json(read_file(path, kMaxBodyJsonBytes), path.string());
}

BodyLayout body_layout_for(const std::filesystem::path& video_dir) {
  const std::filesystem::path path = video_dir / "body.json";
  std::error_code ec;
  // Only a file that is certainly absent means "SMPL"; any other trouble is read_file's error.
  if (!std::filesystem::exists(path, ec) && !ec) return BodyLayout{};
  return read_body_json(path);
}

}  // namespace hoifit
