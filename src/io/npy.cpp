// NumPy .npy reader and writer.
//
// File layout: the magic "\x93NUMPY", a major and a minor version byte, the header length
// (uint16 little endian in version 1.0, uint32 in 2.0 and 3.0), the header, then the raw
// elements. The header is a Python dict literal such as
//   {'descr': '<f4', 'fortran_order': False, 'shape': (6890, 3), }
// padded with spaces and a newline. Version 3.0 only changes the header's encoding from
// latin-1 to UTF-8; every header this reader accepts is ASCII, so the versions parse alike.
#include "hoifit/npy.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"

namespace hoifit {

namespace {

constexpr std::string_view kMagic{"\x93NUMPY", 6};
constexpr std::size_t kMaxHeaderBytes = 64 * 1024;
constexpr std::size_t kMaxDims = 64;  // numpy's own limit (NPY_MAXDIMS)
constexpr std::size_t kAlignment = 64;
constexpr std::size_t kGrowthDigits = 21;  // numpy's GROWTH_AXIS_MAX_DIGITS
constexpr bool kLittleEndianHost = std::endian::native == std::endian::little;

std::string format_shape(const std::vector<std::size_t>& shape) {
  std::string out = "(";
  for (std::size_t d = 0; d < shape.size(); ++d) {
    if (d > 0) out += ", ";
    out += std::to_string(shape[d]);
  }
  return out + (shape.size() == 1 ? ",)" : ")");
}

// The product of the extents, or nullopt when it does not fit size_t.
std::optional<std::size_t> element_count(const std::vector<std::size_t>& shape) {
  std::size_t count = 1;
  for (const std::size_t extent : shape) {
    if (extent != 0 && count > std::numeric_limits<std::size_t>::max() / extent) {
      return std::nullopt;
    }
    count *= extent;
  }
  return count;
}

// What the header says.
struct Header {
  Dtype dtype = Dtype::Float64;
  bool big_endian = false;  // meaningful for multi-byte dtypes only
  bool fortran_order = false;
  std::vector<std::size_t> shape;
};

// Maps a descr string ('<f4', '|u1', ...) to the dtype and byte order. Single-byte types
// take any of '|', '<', '>' (numpy writes '|'; other writers use '<').
std::optional<Header> parse_descr(std::string_view descr) {
  if (descr.size() != 3) return std::nullopt;
  const char order = descr[0];
  const std::string_view type = descr.substr(1);
  Header h;
  if (type == "b1" || type == "u1") {
    if (order != '|' && order != '<' && order != '>') return std::nullopt;
    h.dtype = type == "b1" ? Dtype::Bool : Dtype::UInt8;
    return h;
  }
  if (order != '<' && order != '>') return std::nullopt;
  h.big_endian = order == '>';
  if (type == "i4") {
    h.dtype = Dtype::Int32;
  } else if (type == "i8") {
    h.dtype = Dtype::Int64;
  } else if (type == "f4") {
    h.dtype = Dtype::Float32;
  } else if (type == "f8") {
    h.dtype = Dtype::Float64;
  } else {
    return std::nullopt;
  }
  return h;
}

// A strict parser of the header dict: exactly the keys 'descr' (a dtype string),
// 'fortran_order' (True or False) and 'shape' (a tuple of non-negative integers), each
// once, in any order, with optional whitespace and trailing commas.
class HeaderParser {
 public:
  HeaderParser(std::string_view text, std::string_view name) : text_(text), name_(name) {}

  Header parse() {
    std::optional<std::string_view> descr;
    std::optional<bool> fortran_order;
    std::optional<std::vector<std::size_t>> shape;

    skip_space();
    expect('{', "the header to start with '{'");
    for (;;) {
      skip_space();
      if (consume('}')) break;
      const std::string_view key = parse_string("a quoted key");
      skip_space();
      expect(':', "':' after the key");
      skip_space();
      if (key == "descr") {
        if (descr) fail("duplicate key 'descr'");
        if (peek() == '[') {
          throw bad_input(std::string(name_) + ": unsupported dtype (structured arrays)");
        }
        descr = parse_string("a dtype string for 'descr'");
      } else if (key == "fortran_order") {
        if (fortran_order) fail("duplicate key 'fortran_order'");
        fortran_order = parse_bool();
      } else if (key == "shape") {
        if (shape) fail("duplicate key 'shape'");
        shape = parse_shape();
      } else {
        fail("unknown key " + quote_excerpt(key));
      }
      skip_space();
      if (consume(',')) continue;
      if (consume('}')) break;
      fail("expected ',' or '}' after the value of '" + std::string(key) + "', found " + found());
    }
    skip_space();
    if (pos_ != text_.size()) fail("unexpected text after the dict: " + found());

    if (!descr) fail("missing key 'descr'");
    if (!fortran_order) fail("missing key 'fortran_order'");
    if (!shape) fail("missing key 'shape'");
    std::optional<Header> header = parse_descr(*descr);
    if (!header)
      throw bad_input(std::string(name_) + ": unsupported dtype " + quote_excerpt(*descr));
    header->fortran_order = *fortran_order;
    header->shape = std::move(*shape);
    return *header;
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const {
    throw bad_input(std::string(name_) + ": malformed header: " + problem);
  }

  static bool is_word_char(char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
  }

  char peek() const { return pos_ < text_.size() ? text_[pos_] : '\0'; }

  std::string found() const {
    return pos_ < text_.size() ? quote_excerpt(text_.substr(pos_), 12) : "end of header";
  }

  void skip_space() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t' ||
                                   text_[pos_] == '\n' || text_[pos_] == '\r')) {
      ++pos_;
    }
  }

  bool consume(char c) {
    if (pos_ == text_.size() || text_[pos_] != c) return false;
    ++pos_;
    return true;
  }

  void expect(char c, const char* what) {
    if (!consume(c)) fail(std::string("expected ") + what + ", found " + found());
  }

  // A Python string literal in single or double quotes, without escapes.
  std::string_view parse_string(const char* what) {
    const char quote = peek();
    if (quote != '\'' && quote != '"') fail(std::string("expected ") + what + ", found " + found());
    const std::size_t start = pos_ + 1;
    const std::size_t end = text_.find(quote, start);
    if (end == std::string_view::npos) fail("unterminated string");
    const std::string_view value = text_.substr(start, end - start);
    if (value.find_first_of("\\\n") != std::string_view::npos) {
      fail("unsupported string " + quote_excerpt(value));
    }
    pos_ = end + 1;
    return value;
  }

  bool parse_bool() {
    const std::size_t start = pos_;
    while (pos_ < text_.size() && is_word_char(text_[pos_])) ++pos_;
    const std::string_view word = text_.substr(start, pos_ - start);
    if (word == "True") return true;
    if (word == "False") return false;
    pos_ = start;
    fail("fortran_order must be True or False, found " + found());
  }

  // "()", "(3,)", "(3, 4)" or "(3, 4,)"; "(3)" is an int in Python, not a tuple.
  std::vector<std::size_t> parse_shape() {
    expect('(', "a shape tuple");
    std::vector<std::size_t> shape;
    skip_space();
    if (consume(')')) return shape;
    for (;;) {
      shape.push_back(parse_dimension());
      if (shape.size() > kMaxDims) {
        throw bad_input(std::string(name_) + ": too many dimensions (limit " +
                        std::to_string(kMaxDims) + ")");
      }
      skip_space();
      if (consume(',')) {
        skip_space();
        if (consume(')')) return shape;
        continue;
      }
      if (consume(')')) {
        if (shape.size() == 1) fail("shape (" + std::to_string(shape[0]) + ") is not a tuple");
        return shape;
      }
      fail("bad shape tuple: expected ',' or ')', found " + found());
    }
  }

  std::size_t parse_dimension() {
    const char* first = text_.data() + pos_;
    const char* last = text_.data() + text_.size();
    if (peek() == '-') {
      std::int64_t negative = 0;
      if (std::from_chars(first, last, negative).ec == std::errc() && negative < 0) {
        fail("negative dimension " + std::to_string(negative) + " in shape");
      }
    }
    std::size_t value = 0;
    const auto [end, ec] = std::from_chars(first, last, value);
    if (ec == std::errc::result_out_of_range) fail("dimension too large at " + found());
    if (ec != std::errc()) fail("bad shape tuple: expected a dimension, found " + found());
    pos_ += static_cast<std::size_t>(end - first);
    return value;
  }

  std::string_view text_;
  std::string_view name_;
  std::size_t pos_ = 0;
};

void swap_bytes(std::vector<std::uint8_t>& bytes, std::size_t item_size) {
  for (std::size_t i = 0; i + item_size <= bytes.size(); i += item_size) {
    std::reverse(bytes.begin() + static_cast<std::ptrdiff_t>(i),
                 bytes.begin() + static_cast<std::ptrdiff_t>(i + item_size));
  }
}

// Reorders `count` elements stored first-index-fastest into C order (ndim >= 2).
std::vector<std::uint8_t> fortran_to_c(const std::vector<std::uint8_t>& src,
                                       const std::vector<std::size_t>& shape, std::size_t count,
                                       std::size_t item_size) {
  const std::size_t ndim = shape.size();
  std::vector<std::size_t> c_stride(ndim, 1);
  for (std::size_t d = ndim - 1; d > 0; --d) c_stride[d - 1] = c_stride[d] * shape[d];

  std::vector<std::uint8_t> dst(src.size());
  std::vector<std::size_t> index(ndim, 0);
  std::size_t c_offset = 0;  // C-order position of `index`
  for (std::size_t i = 0; i < count; ++i) {
    std::memcpy(dst.data() + c_offset * item_size, src.data() + i * item_size, item_size);
    for (std::size_t d = 0; d < ndim; ++d) {
      ++index[d];
      c_offset += c_stride[d];
      if (index[d] < shape[d]) break;
      c_offset -= c_stride[d] * shape[d];
      index[d] = 0;
    }
  }
  return dst;
}

std::string format_number(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

template <class S>
S load(const std::uint8_t* p) {
  S value;
  std::memcpy(&value, p, sizeof(S));
  return value;
}

template <class T>
constexpr Dtype dtype_of() {
  if constexpr (std::is_same_v<T, bool>) {
    return Dtype::Bool;
  } else if constexpr (std::is_same_v<T, std::uint8_t>) {
    return Dtype::UInt8;
  } else if constexpr (std::is_same_v<T, std::int32_t>) {
    return Dtype::Int32;
  } else if constexpr (std::is_same_v<T, std::int64_t>) {
    return Dtype::Int64;
  } else if constexpr (std::is_same_v<T, float>) {
    return Dtype::Float32;
  } else {
    static_assert(std::is_same_v<T, double>);
    return Dtype::Float64;
  }
}

// One element of type S converted to T, or an Error when the value would change.
template <class T, class S>
T convert_value(S value, std::size_t index, const NpyArray& arr) {
  bool fits = true;
  if constexpr (std::is_floating_point_v<T>) {
    if constexpr (std::is_same_v<T, float> && std::is_same_v<S, double>) {
      fits = !std::isfinite(value) || std::abs(value) <= std::numeric_limits<float>::max();
    }
  } else if constexpr (std::is_floating_point_v<S>) {
    // [lo, hi) with hi = max + 1 is exact in double for every integer target.
    constexpr double lo = static_cast<double>(std::numeric_limits<T>::min());
    constexpr double hi = static_cast<double>(std::numeric_limits<T>::max()) + 1.0;
    fits = value >= lo && value < hi && value == std::trunc(value);
  } else {
    const auto v = static_cast<std::int64_t>(value);
    fits = v >= static_cast<std::int64_t>(std::numeric_limits<T>::min()) &&
           v <= static_cast<std::int64_t>(std::numeric_limits<T>::max());
  }
  if (!fits) {
    const std::string text = std::is_floating_point_v<S>
                                 ? format_number(static_cast<double>(value))
                                 : std::to_string(static_cast<std::int64_t>(value));
    throw bad_input(arr.name + ": value " + text + " at index " + std::to_string(index) +
                    " does not fit " + std::string(dtype_name(dtype_of<T>())));
  }
  return static_cast<T>(value);
}

template <class T, class S>
void convert_elements(const NpyArray& arr, std::vector<T>& out) {
  if constexpr (std::is_same_v<T, S>) {
    if (!out.empty()) std::memcpy(out.data(), arr.bytes.data(), arr.bytes.size());
  } else {
    for (std::size_t i = 0; i < out.size(); ++i) {
      out[i] = convert_value<T>(load<S>(arr.bytes.data() + i * sizeof(S)), i, arr);
    }
  }
}

template <class S>
void check_finite(const NpyArray& arr, std::string_view name) {
  const std::size_t count = arr.bytes.size() / sizeof(S);
  for (std::size_t i = 0; i < count; ++i) {
    if (!std::isfinite(load<S>(arr.bytes.data() + i * sizeof(S)))) {
      throw bad_input(std::string(name) + ": non-finite value at index " + std::to_string(i));
    }
  }
}

std::string_view little_endian_descr(Dtype dtype) {
  switch (dtype) {
    case Dtype::Bool: return "|b1";
    case Dtype::UInt8: return "|u1";
    case Dtype::Int32: return "<i4";
    case Dtype::Int64: return "<i8";
    case Dtype::Float32: return "<f4";
    case Dtype::Float64: return "<f8";
  }
  throw internal_error("bad Dtype");
}

// The .npy bytes of `count` elements of T at `data`, shape `shape`.
template <class T>
std::string encode_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
                       const T* data) {
  if (shape.size() > kMaxDims) {
    throw internal_error(path.string() + ": cannot write " + std::to_string(shape.size()) +
                         " dimensions (limit " + std::to_string(kMaxDims) + ")");
  }
  const std::optional<std::size_t> count = element_count(shape);
  if (!count || *count > std::numeric_limits<std::size_t>::max() / sizeof(T)) {
    throw internal_error(path.string() + ": cannot write shape " + format_shape(shape) +
                         " (too many elements)");
  }
  if (*count > 0 && data == nullptr) {
    throw internal_error(path.string() + ": no data for shape " + format_shape(shape));
  }

  // The header numpy (>= 1.24) writes, byte for byte: the dict, room for the first extent
  // to grow to kGrowthDigits digits, then spaces and a newline that make magic + version +
  // length + header a multiple of 64 (numpy adds 64 spaces when it already is one).
  std::string header = "{'descr': '" + std::string(little_endian_descr(dtype_of<T>())) +
                       "', 'fortran_order': False, 'shape': " + format_shape(shape) + ", }";
  if (!shape.empty()) header.append(kGrowthDigits - std::to_string(shape[0]).size(), ' ');
  const std::size_t prefix = kMagic.size() + 2 + 2;
  const std::size_t unpadded = prefix + header.size() + 1;
  header.append(kAlignment - unpadded % kAlignment, ' ');
  header += '\n';

  std::string out;
  out.reserve(prefix + header.size() + *count * sizeof(T));
  out += kMagic;
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  out += header;
  for (std::size_t i = 0; i < *count; ++i) {
    if constexpr (std::is_same_v<T, bool>) {
      out += data[i] ? '\x01' : '\x00';
    } else {
      char element[sizeof(T)];
      std::memcpy(element, &data[i], sizeof(T));
      if constexpr (!kLittleEndianHost) std::reverse(element, element + sizeof(T));
      out.append(element, sizeof(T));
    }
  }
  return out;
}

}  // namespace

std::string_view dtype_name(Dtype dtype) {
  switch (dtype) {
    case Dtype::Bool: return "bool";
    case Dtype::UInt8: return "uint8";
    case Dtype::Int32: return "int32";
    case Dtype::Int64: return "int64";
    case Dtype::Float32: return "float32";
    case Dtype::Float64: return "float64";
  }
  throw internal_error("bad Dtype");
}

std::size_t dtype_size(Dtype dtype) {
  switch (dtype) {
    case Dtype::Bool:
    case Dtype::UInt8: return 1;
    case Dtype::Int32:
    case Dtype::Float32: return 4;
    case Dtype::Int64:
    case Dtype::Float64: return 8;
  }
  throw internal_error("bad Dtype");
}

std::size_t NpyArray::size() const {
  std::size_t count = 1;
  for (const std::size_t extent : shape) count *= extent;
  return count;
}

template <NpyElement T>
std::vector<T> NpyArray::as() const {
  const std::size_t count = size();
  if (bytes.size() != count * dtype_size(dtype)) {
    throw internal_error(name + ": NpyArray holds " + std::to_string(bytes.size()) +
                         " bytes for shape " + format_shape(shape) + " of " +
                         std::string(dtype_name(dtype)));
  }
  std::vector<T> out(count);
  switch (dtype) {
    case Dtype::Bool:  // stored as bytes 0 and 1
    case Dtype::UInt8: convert_elements<T, std::uint8_t>(*this, out); break;
    case Dtype::Int32: convert_elements<T, std::int32_t>(*this, out); break;
    case Dtype::Int64: convert_elements<T, std::int64_t>(*this, out); break;
    case Dtype::Float32: convert_elements<T, float>(*this, out); break;
    case Dtype::Float64: convert_elements<T, double>(*this, out); break;
  }
  return out;
}

template std::vector<bool> NpyArray::as<bool>() const;
template std::vector<std::uint8_t> NpyArray::as<std::uint8_t>() const;
template std::vector<std::int32_t> NpyArray::as<std::int32_t>() const;
template std::vector<std::int64_t> NpyArray::as<std::int64_t>() const;
template std::vector<float> NpyArray::as<float>() const;
template std::vector<double> NpyArray::as<double>() const;

NpyArray parse_npy(std::string_view bytes, std::string_view name) {
  const std::string where(name);
  if (bytes.empty()) throw bad_input(where + ": empty file");
  if (!bytes.starts_with(kMagic.substr(0, std::min(bytes.size(), kMagic.size())))) {
    throw bad_input(where + ": not a .npy file (bad magic)");
  }
  if (bytes.size() < kMagic.size() + 2) throw bad_input(where + ": truncated header");
  const auto major = static_cast<unsigned char>(bytes[6]);
  const auto minor = static_cast<unsigned char>(bytes[7]);
  if (major < 1 || major > 3 || minor != 0) {
    throw bad_input(where + ": unsupported .npy format version " + std::to_string(major) + "." +
                    std::to_string(minor));
  }
  const std::size_t length_bytes = major == 1 ? 2 : 4;
  const std::size_t prefix = kMagic.size() + 2 + length_bytes;
  if (bytes.size() < prefix) throw bad_input(where + ": truncated header");
  std::size_t header_size = 0;
  for (std::size_t i = 0; i < length_bytes; ++i) {
    header_size |= std::size_t{static_cast<unsigned char>(bytes[8 + i])} << (8 * i);
  }
  if (header_size > kMaxHeaderBytes) {
    throw bad_input(where + ": oversized header (" + std::to_string(header_size) +
                    " bytes, limit " + std::to_string(kMaxHeaderBytes) + ")");
  }
  if (bytes.size() - prefix < header_size) {
    throw bad_input(where + ": truncated header: expected " + std::to_string(header_size) +
                    " bytes, found " + std::to_string(bytes.size() - prefix));
  }
  const Header header = HeaderParser(bytes.substr(prefix, header_size), name).parse();

  const std::size_t item_size = dtype_size(header.dtype);
  const std::optional<std::size_t> count = element_count(header.shape);
  if (!count || *count > std::numeric_limits<std::size_t>::max() / item_size) {
    throw bad_input(where + ": shape " + format_shape(header.shape) + " has too many elements");
  }
  const std::size_t expected = *count * item_size;
  const std::size_t found = bytes.size() - prefix - header_size;
  if (found != expected) {
    throw bad_input(where + (found < expected ? ": truncated" : ": trailing data after the array") +
                    ": expected " + std::to_string(expected) + " bytes of data, found " +
                    std::to_string(found));
  }

  NpyArray arr;
  arr.dtype = header.dtype;
  arr.name = where;
  const std::string_view data = bytes.substr(prefix + header_size);
  arr.bytes.assign(data.begin(), data.end());
  if (header.dtype == Dtype::Bool) {
    const auto bad =
        std::find_if(arr.bytes.begin(), arr.bytes.end(), [](std::uint8_t b) { return b > 1; });
    if (bad != arr.bytes.end()) {
      throw bad_input(where + ": invalid bool value " + std::to_string(*bad) + " at index " +
                      std::to_string(bad - arr.bytes.begin()));
    }
  }
  if (item_size > 1 && header.big_endian == kLittleEndianHost) swap_bytes(arr.bytes, item_size);
  if (header.fortran_order && header.shape.size() >= 2) {
    arr.bytes = fortran_to_c(arr.bytes, header.shape, *count, item_size);
  }
  arr.shape = header.shape;
  return arr;
}

NpyArray read_npy(const std::filesystem::path& path) {
  return parse_npy(read_file(path), path.string());
}

void expect_shape(const NpyArray& arr, const std::vector<std::int64_t>& expected,
                  std::string_view name) {
  bool match = arr.shape.size() == expected.size();
  std::string text = "(";
  for (std::size_t d = 0; d < expected.size(); ++d) {
    if (expected[d] < -1) {
      throw internal_error("expect_shape: bad expected extent " + std::to_string(expected[d]));
    }
    if (d > 0) text += ", ";
    text += expected[d] == -1 ? "*" : std::to_string(expected[d]);
    if (match && expected[d] != -1) {
      match = arr.shape[d] == static_cast<std::size_t>(expected[d]);
    }
  }
  text += expected.size() == 1 ? ",)" : ")";
  if (!match) {
    throw bad_input(std::string(name) + ": expected shape " + text + ", found " +
                    format_shape(arr.shape));
  }
}

void require_finite(const NpyArray& arr, std::string_view name) {
  if (arr.dtype == Dtype::Float32) check_finite<float>(arr, name);
  if (arr.dtype == Dtype::Float64) check_finite<double>(arr, name);
}

void write_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
               const bool* data) {
  write_file_atomic(path, encode_npy(path, shape, data));
}
void write_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
               const std::uint8_t* data) {
  write_file_atomic(path, encode_npy(path, shape, data));
}
void write_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
               const std::int32_t* data) {
  write_file_atomic(path, encode_npy(path, shape, data));
}
void write_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
               const std::int64_t* data) {
  write_file_atomic(path, encode_npy(path, shape, data));
}
void write_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
               const float* data) {
  write_file_atomic(path, encode_npy(path, shape, data));
}
void write_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
               const double* data) {
  write_file_atomic(path, encode_npy(path, shape, data));
}

}  // namespace hoifit
