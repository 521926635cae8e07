// Wavefront OBJ reader and writer. The reader walks the text once with string_views and
// std::from_chars (locale-independent, no per-token allocation).
#include "hoifit/obj.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <string>

#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"

namespace hoifit {

namespace {

constexpr std::size_t kMaxVertexValues = 7;  // x y z plus w, or plus r g b (or w r g b)

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// The next whitespace-separated token of `rest` (empty at the end), removed from it.
std::string_view next_token(std::string_view& rest) {
  std::size_t start = 0;
  while (start < rest.size() && is_space(rest[start])) ++start;
  std::size_t end = start;
  while (end < rest.size() && !is_space(rest[end])) ++end;
  const std::string_view token = rest.substr(start, end - start);
  rest.remove_prefix(end);
  return token;
}

bool is_ignored_statement(std::string_view keyword) {
  static constexpr std::string_view kIgnored[] = {"vt", "vn", "vp",     "g",      "o",
                                                  "s",  "l",  "usemtl", "mtllib", "p"};
  for (const std::string_view k : kIgnored) {
    if (keyword == k) return true;
  }
  return false;
}

class ObjParser {
 public:
  ObjParser(std::string_view text, std::string_view name, const ObjReadOptions& options)
      : text_(text), name_(name), options_(options) {}

  ObjMesh parse() {
    std::size_t pos = 0;
    while (pos < text_.size()) {
      std::size_t end = text_.find('\n', pos);
      if (end == std::string_view::npos) end = text_.size();
      ++line_;
      parse_line(text_.substr(pos, end - pos));
      pos = end + 1;
    }
    if (mesh_.positions.empty()) throw bad_input(std::string(name_) + ": no vertices");
    if (options_.require_faces && mesh_.triangles.empty()) {
      throw bad_input(std::string(name_) + ": no faces");
    }
    return std::move(mesh_);
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const {
    throw bad_input(std::string(name_) + ":line " + std::to_string(line_) + ": " + problem);
  }

  void parse_line(std::string_view line) {
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    const std::string_view keyword = next_token(line);
    if (keyword.empty() || is_ignored_statement(keyword)) return;
    if (keyword == "v") {
      parse_vertex(line);
    } else if (keyword == "f") {
      parse_face(line);
    } else {
      fail("unknown statement " + quote_excerpt(keyword));
    }
  }

  void parse_vertex(std::string_view rest) {
    std::array<float, 3> position{};
    std::size_t values = 0;
    for (std::string_view token = next_token(rest); !token.empty(); token = next_token(rest)) {
      const float value = parse_float(token);
      if (values < 3) {
        if (!std::isfinite(value)) fail("non-finite coordinate " + quote_excerpt(token));
        position[values] = value;
      }
      ++values;
    }
    if (values < 3 || values > kMaxVertexValues) {
      fail("vertex with " + std::to_string(values) + " values (expected 3 to " +
           std::to_string(kMaxVertexValues) + ")");
    }
    if (mesh_.positions.size() == std::numeric_limits<std::uint32_t>::max()) {
      fail("too many vertices");
    }
    mesh_.positions.push_back(position);
  }

  float parse_float(std::string_view token) const {
    // from_chars takes no leading '+', which some writers emit.
    if (token.size() > 1 && token[0] == '+' && token[1] != '-' && token[1] != '+') {
      token.remove_prefix(1);
    }
    const char* first = token.data();
    const char* last = first + token.size();
    float value = 0;
    const auto [end, ec] = std::from_chars(first, last, value);
    if (ec == std::errc::result_out_of_range && end == last) {
      // from_chars reports underflow as out of range too; a value that is finite as a
      // double and below 1 in magnitude rounds to a (signed) zero float.
      double wide = 0;
      const auto [wide_end, wide_ec] = std::from_chars(first, last, wide);
      if (wide_ec == std::errc() && wide_end == last && std::abs(wide) < 1) {
        return static_cast<float>(wide);
      }
      fail("number " + quote_excerpt(token) + " out of range");
    }
    if (ec != std::errc() || end != last) fail("not a number: " + quote_excerpt(token));
    return value;
  }

  void parse_face(std::string_view rest) {
    corners_.clear();
    for (std::string_view token = next_token(rest); !token.empty(); token = next_token(rest)) {
      corners_.push_back(parse_corner(token));
    }
    if (corners_.size() < 3) {
      fail("face with " + std::to_string(corners_.size()) + " vertices (need at least 3)");
    }
    for (std::size_t i = 1; i + 1 < corners_.size(); ++i) {
      mesh_.triangles.push_back({corners_[0], corners_[i], corners_[i + 1]});
    }
  }

  // i, i/j, i//k or i/j/k; returns the 0-based vertex index.
  std::uint32_t parse_corner(std::string_view token) const {
    const std::size_t slash1 = token.find('/');
    const std::string_view vertex = token.substr(0, slash1);
    if (slash1 != std::string_view::npos) {
      const std::string_view after = token.substr(slash1 + 1);
      const std::size_t slash2 = after.find('/');
      const std::string_view texture = after.substr(0, slash2);
      const bool has_normal = slash2 != std::string_view::npos;
      const std::string_view normal = has_normal ? after.substr(slash2 + 1) : std::string_view();
      // The texture part may be empty only in i//k.
      const bool texture_ok = texture.empty() ? has_normal : is_reference(texture);
      const bool normal_ok = !has_normal || is_reference(normal);
      if (!texture_ok || !normal_ok) fail("bad face vertex " + quote_excerpt(token));
    }
    return resolve_vertex(vertex, token);
  }

  // A non-zero integer, as texture and normal references must be.
  static bool is_reference(std::string_view text) {
    std::int64_t value = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    return ec == std::errc() && end == text.data() + text.size() && value != 0;
  }

  std::uint32_t resolve_vertex(std::string_view text, std::string_view token) const {
    const char* last = text.data() + text.size();
    std::int64_t index = 0;
    const auto [end, ec] = std::from_chars(text.data(), last, index);
    if (end != last || (ec != std::errc() && ec != std::errc::result_out_of_range)) {
      fail("bad face vertex " + quote_excerpt(token));
    }
    if (ec == std::errc::result_out_of_range) fail_out_of_range(quote_excerpt(text));
    if (index == 0) fail("face index 0 is invalid (OBJ indices start at 1)");
    // The vertex count is below 2^32, so these conversions are exact.
    const auto count = static_cast<std::int64_t>(mesh_.positions.size());
    if (index > count || index < -count) fail_out_of_range(std::to_string(index));
    return static_cast<std::uint32_t>(index > 0 ? index - 1 : count + index);
  }

  [[noreturn]] void fail_out_of_range(const std::string& index) const {
    fail("face index " + index + " out of range (" + std::to_string(mesh_.positions.size()) +
         " vertices)");
  }

  std::string_view text_;
  std::string_view name_;
  ObjReadOptions options_;
  std::size_t line_ = 0;
  ObjMesh mesh_;
  std::vector<std::uint32_t> corners_;  // of the face being parsed, reused across faces
};

template <class T>
void append_number(std::string& out, T value) {
  char buffer[32];
  std::to_chars_result result;
  if constexpr (std::is_floating_point_v<T>) {
    result = std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::general, 9);
  } else {
    result = std::to_chars(buffer, buffer + sizeof buffer, value);
  }
  out.append(buffer, result.ptr);
}

}  // namespace

ObjMesh parse_obj(std::string_view text, std::string_view name, const ObjReadOptions& options) {
  return ObjParser(text, name, options).parse();
}

ObjMesh read_obj(const std::filesystem::path& path, const ObjReadOptions& options) {
  return parse_obj(read_file(path), path.string(), options);
}

void write_obj(const std::filesystem::path& path, const ObjMesh& mesh) {
  std::string out;
  out.reserve(mesh.positions.size() * 40 + mesh.triangles.size() * 24);
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const std::array<float, 3>& p = mesh.positions[i];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
      throw internal_error(path.string() + ": cannot write non-finite vertex " + std::to_string(i));
    }
    out += 'v';
    for (const float c : p) {
      out += ' ';
      append_number(out, c);
    }
    out += '\n';
  }
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    out += 'f';
    for (const std::uint32_t v : mesh.triangles[i]) {
      if (v >= mesh.positions.size()) {
        throw internal_error(path.string() + ": triangle " + std::to_string(i) + " uses vertex " +
                             std::to_string(v) + " of " + std::to_string(mesh.positions.size()));
      }
      out += ' ';
      append_number(out, std::uint64_t{v} + 1);
    }
    out += '\n';
  }
  write_file_atomic(path, out);
}

}  // namespace hoifit
