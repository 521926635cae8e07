// The .npy reader and writer: round trips of every dtype, hand-built files for the variants
// numpy can write (big endian, Fortran order, format 2.0 and 3.0, bool), and a corpus of
// broken files, each of which must give a one-line Error naming the file and the reason.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "hoifit/error.hpp"
#include "hoifit/fileio.hpp"
#include "hoifit/npy.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using hoifit::Dtype;
using hoifit::NpyArray;

namespace {

using hoifit::test::throws_with;
using TempDir = hoifit::test::TaggedTempDir<"hoifit_npy">;  // /tmp/hoifit_npy_XXXXXX

// A .npy file image: magic, version major.0, the header length (2 bytes for version 1,
// 4 otherwise, little endian), the header text exactly as given, then the data.
std::string npy_bytes(std::string_view header, std::string_view data, int major = 1) {
  std::string out("\x93NUMPY", 6);
  out += static_cast<char>(major);
  out += '\0';
  const std::size_t length_bytes = major == 1 ? 2 : 4;
  for (std::size_t i = 0; i < length_bytes; ++i) {
    out += static_cast<char>((header.size() >> (8 * i)) & 0xff);
  }
  out += header;
  out += data;
  return out;
}

// The bytes of `values` in little (or big) endian order.
template <class T>
std::string raw(const std::vector<T>& values, bool big_endian = false) {
  std::string out;
  for (const T v : values) {
    char element[sizeof(T)];
    std::memcpy(element, &v, sizeof(T));
    if (big_endian == (std::endian::native == std::endian::little)) {
      std::reverse(element, element + sizeof(T));
    }
    out.append(element, sizeof(T));
  }
  return out;
}

std::string header_for(std::string_view descr, std::string_view shape, bool fortran = false) {
  return "{'descr': '" + std::string(descr) +
         "', 'fortran_order': " + (fortran ? "True" : "False") +
         ", 'shape': " + std::string(shape) + ", }\n";
}

template <class T>
void check_round_trip(const fs::path& dir, Dtype dtype, const std::vector<std::size_t>& shape,
                      const std::vector<T>& values) {
  const fs::path path = dir / "round_trip.npy";
  if constexpr (std::is_same_v<T, bool>) {
    const std::unique_ptr<bool[]> data(new bool[values.size()]);
    std::copy(values.begin(), values.end(), data.get());
    hoifit::write_npy(path, shape, data.get());
  } else {
    hoifit::write_npy(path, shape, values.data());
  }
  const NpyArray arr = hoifit::read_npy(path);
  EXPECT_EQ(arr.shape, shape);
  EXPECT_EQ(arr.dtype, dtype);
  EXPECT_EQ(arr.name, path.string());
  EXPECT_EQ(arr.as<T>(), values);
}

}  // namespace

TEST(NpyRoundTrip, EveryDtypeAndShape) {
  TempDir dir;
  const std::vector<std::vector<std::size_t>> shapes = {{}, {0}, {5}, {2, 3}, {0, 3}, {2, 3, 4}};
  for (const std::vector<std::size_t>& shape : shapes) {
    std::size_t count = 1;
    for (const std::size_t extent : shape) count *= extent;
    std::vector<bool> b(count);
    std::vector<std::uint8_t> u8(count);
    std::vector<std::int32_t> i32(count);
    std::vector<std::int64_t> i64(count);
    std::vector<float> f32(count);
    std::vector<double> f64(count);
    for (std::size_t i = 0; i < count; ++i) {
      b[i] = i % 3 == 0;
      u8[i] = static_cast<std::uint8_t>(250 + i);
      i32[i] = static_cast<std::int32_t>(i) * -100000 + 7;
      i64[i] = (std::int64_t{1} << 40) * static_cast<std::int64_t>(i) - 3;
      f32[i] = 0.1f * static_cast<float>(i) - 1e-30f;
      f64[i] = std::sqrt(static_cast<double>(i)) * 1e200;
    }
    SCOPED_TRACE("shape of " + std::to_string(shape.size()) + " dimensions, " +
                 std::to_string(count) + " elements");
    check_round_trip(dir.path(), Dtype::Bool, shape, b);
    check_round_trip(dir.path(), Dtype::UInt8, shape, u8);
    check_round_trip(dir.path(), Dtype::Int32, shape, i32);
    check_round_trip(dir.path(), Dtype::Int64, shape, i64);
    check_round_trip(dir.path(), Dtype::Float32, shape, f32);
    check_round_trip(dir.path(), Dtype::Float64, shape, f64);
  }
}

TEST(NpyWrite, HeaderIsNumpysAndAligned) {
  TempDir dir;
  const fs::path path = dir.path() / "a.npy";
  const std::vector<float> data(6890 * 3, 1.0f);
  hoifit::write_npy(path, {6890, 3}, data.data());
  const std::string bytes = hoifit::read_file(path);
  ASSERT_GE(bytes.size(), 10u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x93NUMPY\x01\x00", 8));
  const std::size_t header_size =
      static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
  EXPECT_EQ((10 + header_size) % 64, 0u);
  const std::string header = bytes.substr(10, header_size);
  // What np.save (numpy 1.24) writes for np.ones((6890, 3), np.float32).
  const std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (6890, 3), }";
  EXPECT_EQ(header, dict + std::string(128 - 10 - dict.size() - 1, ' ') + "\n");
  EXPECT_EQ(bytes.size(), 10 + header_size + data.size() * sizeof(float));
}

TEST(NpyWrite, NullDataForEmptyShapeAndErrors) {
  TempDir dir;
  const fs::path path = dir.path() / "empty.npy";
  hoifit::write_npy(path, {0, 3}, static_cast<const double*>(nullptr));
  EXPECT_EQ(hoifit::read_npy(path).shape, (std::vector<std::size_t>{0, 3}));

  const fs::path missing = dir.path() / "no_such_dir" / "x.npy";
  const float one = 1.0f;
  EXPECT_TRUE(throws_with([&] { hoifit::write_npy(missing, {1}, &one); },
                          {missing.string(), "No such file"}));
  EXPECT_FALSE(fs::exists(missing.parent_path()));
}

TEST(NpyRead, BigEndian) {
  const NpyArray f8 = hoifit::parse_npy(
      npy_bytes(header_for(">f8", "(3,)"), raw<double>({1.5, -2.0, 1e-300}, true)), "be.npy");
  EXPECT_EQ(f8.dtype, Dtype::Float64);
  EXPECT_EQ(f8.as<double>(), (std::vector<double>{1.5, -2.0, 1e-300}));

  const NpyArray f4 = hoifit::parse_npy(
      npy_bytes(header_for(">f4", "(2,)"), raw<float>({0.25f, -3.0f}, true)), "be.npy");
  EXPECT_EQ(f4.as<float>(), (std::vector<float>{0.25f, -3.0f}));

  const NpyArray i4 = hoifit::parse_npy(
      npy_bytes(header_for(">i4", "(2,)"), raw<std::int32_t>({-2, 123456789}, true)), "be.npy");
  EXPECT_EQ(i4.as<std::int32_t>(), (std::vector<std::int32_t>{-2, 123456789}));

  const std::int64_t big = -(std::int64_t{1} << 50) - 5;
  const NpyArray i8 = hoifit::parse_npy(
      npy_bytes(header_for(">i8", "(1,)"), raw<std::int64_t>({big}, true)), "be.npy");
  EXPECT_EQ(i8.as<std::int64_t>(), (std::vector<std::int64_t>{big}));
}

TEST(NpyRead, FortranOrderIsTransposedToC) {
  // A 2x3 matrix [[0, 1, 2], [3, 4, 5]] stored column by column.
  const NpyArray m = hoifit::parse_npy(
      npy_bytes(header_for("<i4", "(2, 3)", true), raw<std::int32_t>({0, 3, 1, 4, 2, 5})), "f.npy");
  EXPECT_EQ(m.shape, (std::vector<std::size_t>{2, 3}));
  EXPECT_EQ(m.as<std::int32_t>(), (std::vector<std::int32_t>{0, 1, 2, 3, 4, 5}));

  // 2x3x4, element value = its C-order index, stored first index fastest, big endian.
  std::vector<double> fortran(24);
  for (std::size_t k = 0; k < 4; ++k) {
    for (std::size_t j = 0; j < 3; ++j) {
      for (std::size_t i = 0; i < 2; ++i) {
        fortran[i + 2 * (j + 3 * k)] = static_cast<double>(i * 12 + j * 4 + k);
      }
    }
  }
  const NpyArray t = hoifit::parse_npy(
      npy_bytes(header_for(">f8", "(2, 3, 4)", true), raw(fortran, true)), "f.npy");
  std::vector<double> expected(24);
  for (std::size_t i = 0; i < 24; ++i) expected[i] = static_cast<double>(i);
  EXPECT_EQ(t.as<double>(), expected);
}

TEST(NpyRead, Versions2And3) {
  for (const int major : {2, 3}) {
    const NpyArray a = hoifit::parse_npy(
        npy_bytes(header_for("<f4", "(2,)"), raw<float>({1.0f, 2.0f}), major), "v.npy");
    EXPECT_EQ(a.as<float>(), (std::vector<float>{1.0f, 2.0f}));
  }
}

TEST(NpyRead, Bool) {
  const NpyArray a = hoifit::parse_npy(
      npy_bytes(header_for("|b1", "(4,)"), std::string("\x01\x00\x00\x01", 4)), "b.npy");
  EXPECT_EQ(a.dtype, Dtype::Bool);
  EXPECT_EQ(a.as<bool>(), (std::vector<bool>{true, false, false, true}));
  EXPECT_EQ(a.as<float>(), (std::vector<float>{1, 0, 0, 1}));
  EXPECT_TRUE(throws_with(
      [] { hoifit::parse_npy(npy_bytes(header_for("|b1", "(2,)"), "\x01\x02"), "b.npy"); },
      {"b.npy", "invalid bool value 2 at index 1"}));
}

TEST(NpyRead, ScalarAndLenientHeaderSyntax) {
  const NpyArray scalar =
      hoifit::parse_npy(npy_bytes(header_for("<f8", "()"), raw<double>({42.0})), "s.npy");
  EXPECT_TRUE(scalar.shape.empty());
  EXPECT_EQ(scalar.as<double>(), (std::vector<double>{42.0}));

  // Any key order, double quotes, extra whitespace and newlines, no trailing comma, and
  // trailing commas inside the shape tuple.
  const std::string header =
      "  {\"shape\" : ( 2 ,3, ) ,\n 'fortran_order':False,'descr':\t'<u1'}   \n";
  const NpyArray a = hoifit::parse_npy(npy_bytes(header, "abcdef"), "h.npy");
  EXPECT_EQ(a.shape, (std::vector<std::size_t>{2, 3}));
  EXPECT_EQ(a.as<std::uint8_t>()[5], 'f');
}

TEST(NpyRead, ConversionsCheckValues) {
  const auto f64 = [](std::vector<double> values) {
    return hoifit::parse_npy(
        npy_bytes(header_for("<f8", "(" + std::to_string(values.size()) + ",)"), raw(values)),
        "c.npy");
  };
  EXPECT_EQ(f64({3.0, -2.0}).as<std::int32_t>(), (std::vector<std::int32_t>{3, -2}));
  EXPECT_EQ(f64({0.5}).as<float>(), (std::vector<float>{0.5f}));
  EXPECT_TRUE(std::isnan(f64({NAN}).as<float>()[0]));
  EXPECT_TRUE(throws_with([&] { f64({1e300}).as<float>(); }, {"c.npy", "index 0", "float32"}));
  EXPECT_TRUE(throws_with(
      [&] {
        f64({0, 1.5}).as<std::int32_t>();
      },
      {"c.npy", "value 1.5 at index 1", "int32"}));
  EXPECT_TRUE(throws_with([&] { f64({NAN}).as<std::int64_t>(); }, {"c.npy", "int64"}));
  EXPECT_TRUE(throws_with([&] { f64({9.3e18}).as<std::int64_t>(); }, {"c.npy", "int64"}));
  EXPECT_TRUE(throws_with([&] { f64({2.0}).as<bool>(); }, {"c.npy", "bool"}));

  const NpyArray i64 = hoifit::parse_npy(
      npy_bytes(header_for("<i8", "(3,)"), raw<std::int64_t>({0, 255, 300})), "i.npy");
  EXPECT_EQ(i64.as<double>(), (std::vector<double>{0, 255, 300}));
  EXPECT_TRUE(throws_with([&] { i64.as<std::uint8_t>(); },
                          {"i.npy", "value 300 at index 2 does not fit uint8"}));
  const NpyArray i32 =
      hoifit::parse_npy(npy_bytes(header_for("<i4", "(1,)"), raw<std::int32_t>({-1})), "i.npy");
  EXPECT_TRUE(throws_with([&] { i32.as<std::uint8_t>(); }, {"i.npy", "value -1", "uint8"}));
}

TEST(NpyRead, ExpectShape) {
  const NpyArray a =
      hoifit::parse_npy(npy_bytes(header_for("|u1", "(4, 3)"), std::string(12, '\0')), "pts.npy");
  hoifit::expect_shape(a, {4, 3}, "pts.npy");
  hoifit::expect_shape(a, {-1, 3}, "pts.npy");
  EXPECT_TRUE(throws_with(
      [&] {
        hoifit::expect_shape(a, {4, 2}, "pts.npy");
      },
      {"pts.npy: expected shape (4, 2), found (4, 3)"}));
  EXPECT_TRUE(throws_with(
      [&] {
        hoifit::expect_shape(a, {-1, 2}, "pts.npy");
      },
      {"pts.npy: expected shape (*, 2), found (4, 3)"}));
  EXPECT_TRUE(throws_with([&] { hoifit::expect_shape(a, {12}, "pts.npy"); },
                          {"pts.npy: expected shape (12,), found (4, 3)"}));
}

TEST(NpyRead, RequireFinite) {
  const NpyArray f = hoifit::parse_npy(
      npy_bytes(header_for("<f4", "(5,)"), raw<float>({0, 1, 2, 3, NAN})), "nan.npy");
  EXPECT_TRUE(throws_with([&] { hoifit::require_finite(f, "nan.npy"); },
                          {"nan.npy: non-finite value at index 4"}));
  const NpyArray d = hoifit::parse_npy(
      npy_bytes(header_for(">f8", "(2,)"), raw<double>({INFINITY, 0}, true)), "inf.npy");
  EXPECT_TRUE(throws_with([&] { hoifit::require_finite(d, "inf.npy"); },
                          {"inf.npy: non-finite value at index 0"}));
  const NpyArray i =
      hoifit::parse_npy(npy_bytes(header_for("<i4", "(1,)"), raw<std::int32_t>({7})), "i.npy");
  hoifit::require_finite(i, "i.npy");
}

TEST(NpyRead, MissingFileAndDirectory) {
  TempDir dir;
  const fs::path missing = dir.path() / "nope.npy";
  EXPECT_TRUE(throws_with([&] { hoifit::read_npy(missing); }, {missing.string(), "no such file"}));
  EXPECT_TRUE(throws_with([&] { hoifit::read_npy(dir.path()); }, {"is a directory"}));
}

// Each broken file must be refused with a message that names the file and the reason.
TEST(NpyBroken, Corpus) {
  const std::string good_header = header_for("<f4", "(2, 3)");
  const std::string good_data = raw<float>({1, 2, 3, 4, 5, 6});
  struct Case {
    const char* what;
    std::string bytes;
    std::vector<std::string_view> reasons;
  };
  const std::string oversized = [] {
    std::string b = npy_bytes("", "", 2);
    b[8] = '\x70';  // header length 70000 (0x11170)
    b[9] = '\x11';
    b[10] = '\x01';
    return b + std::string(100, ' ');
  }();
  const std::vector<Case> cases = {
      {"empty file", "", {"empty file"}},
      {"bad magic", "\x93NUMPZ\x01\x00" + std::string(100, ' '), {"bad magic"}},
      {"text file", "hello world", {"bad magic"}},
      {"magic only", "\x93NUM", {"truncated header"}},
      {"no header length", std::string("\x93NUMPY\x01\x00\x10", 9), {"truncated header"}},
      {"version 4.0",
       npy_bytes(good_header, good_data, 4),
       {"unsupported .npy format version 4.0"}},
      {"truncated header",
       npy_bytes(good_header, "").substr(0, 40),
       {"truncated header: expected", "found 30"}},
      {"oversized header", oversized, {"oversized header (70000 bytes, limit 65536)"}},
      {"truncated data",
       npy_bytes(good_header, good_data.substr(0, 20)),
       {"truncated: expected 24 bytes of data, found 20"}},
      {"trailing garbage",
       npy_bytes(good_header, good_data + "xyz"),
       {"trailing data", "expected 24 bytes of data, found 27"}},
      {"complex dtype",
       npy_bytes(header_for("<c8", "(1,)"), "12345678"),
       {"unsupported dtype '<c8'"}},
      {"unicode dtype",
       npy_bytes(header_for("<U4", "(1,)"), "1234567812345678"),
       {"unsupported dtype '<U4'"}},
      {"uint16 dtype", npy_bytes(header_for("<u2", "(1,)"), "12"), {"unsupported dtype '<u2'"}},
      {"multi-byte with |",
       npy_bytes(header_for("|f4", "(1,)"), "1234"),
       {"unsupported dtype '|f4'"}},
      {"structured dtype",
       npy_bytes("{'descr': [('x', '<f4')], 'fortran_order': False, 'shape': (1,), }", "1234"),
       {"unsupported dtype (structured arrays)"}},
      {"missing shape",
       npy_bytes("{'descr': '<f4', 'fortran_order': False, }", "1234"),
       {"malformed header: missing key 'shape'"}},
      {"missing descr",
       npy_bytes("{'fortran_order': False, 'shape': (1,), }", "1234"),
       {"malformed header: missing key 'descr'"}},
      {"duplicate key",
       npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (1,), 'shape': (1,)}", "1234"),
       {"malformed header: duplicate key 'shape'"}},
      {"unknown key",
       npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (1,), 'align': 1}", "1234"),
       {"malformed header: unknown key 'align'"}},
      {"double comma in shape",
       npy_bytes(header_for("<f4", "(3,,)"), "123412341234"),
       {"malformed header: bad shape tuple: expected a dimension, found ',)"}},
      {"int instead of tuple",
       npy_bytes(header_for("<f4", "(3)"), "123412341234"),
       {"malformed header: shape (3) is not a tuple"}},
      {"list instead of tuple",
       npy_bytes(header_for("<f4", "[3]"), "123412341234"),
       {"malformed header: expected a shape tuple, found '[3]"}},
      {"unclosed tuple",
       npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (3", ""),
       {"malformed header: bad shape tuple: expected ',' or ')', found end of header"}},
      {"negative dimension",
       npy_bytes(header_for("<f4", "(-1,)"), ""),
       {"malformed header: negative dimension -1 in shape"}},
      {"float dimension",
       npy_bytes(header_for("<f4", "(2.5,)"), ""),
       {"malformed header: bad shape tuple: expected ',' or ')', found '.5,)"}},
      {"huge dimension",
       npy_bytes(header_for("<f4", "(123456789012345678901234567890,)"), ""),
       {"malformed header: dimension too large"}},
      {"element count overflow",
       npy_bytes(header_for("<f4", "(4294967296, 4294967296, 4294967296)"), ""),
       {"shape (4294967296, 4294967296, 4294967296) has too many elements"}},
      {"byte count overflow",
       npy_bytes(header_for("<f8", "(4611686018427387904,)"), ""),
       {"has too many elements"}},
      {"fortran_order as int",
       npy_bytes("{'descr': '<f4', 'fortran_order': 0, 'shape': (1,), }", "1234"),
       {"malformed header: fortran_order must be True or False, found '0"}},
      {"fortran_order as string",
       npy_bytes("{'descr': '<f4', 'fortran_order': 'False', 'shape': (1,), }", "1234"),
       {"fortran_order must be True or False"}},
      {"fortran_order lower case",
       npy_bytes("{'descr': '<f4', 'fortran_order': false, 'shape': (1,), }", "1234"),
       {"fortran_order must be True or False, found 'false"}},
      {"not a dict",
       npy_bytes("('<f4', False, (1,))", "1234"),
       {"malformed header: expected the header to start with '{'"}},
      {"unquoted key",
       npy_bytes("{descr: '<f4'}", "1234"),
       {"malformed header: expected a quoted key, found 'descr"}},
      {"missing colon", npy_bytes("{'descr' '<f4'}", "1234"), {"expected ':' after the key"}},
      {"missing comma",
       npy_bytes("{'descr': '<f4' 'fortran_order': False, 'shape': (1,)}", "1234"),
       {"expected ',' or '}' after the value of 'descr'"}},
      {"unterminated string",
       npy_bytes("{'descr': '<f4}", "1234"),
       {"malformed header: unterminated string"}},
      {"text after the dict",
       npy_bytes(header_for("<f4", "(1,)") + "x", "1234"),
       {"malformed header: unexpected text after the dict: 'x'"}},
      {"binary junk in header",
       npy_bytes(std::string("{'\x01\xff': 1}", 10), "1234"),
       {"malformed header: unknown key '\\x01\\xff'"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    std::vector<std::string_view> parts = c.reasons;
    parts.push_back("broken.npy: ");
    EXPECT_TRUE(throws_with([&] { hoifit::parse_npy(c.bytes, "broken.npy"); }, parts));
  }
}

TEST(NpyBroken, TooManyDimensions) {
  std::string shape = "(";
  for (int i = 0; i < 65; ++i) shape += "1,";
  shape += ")";
  EXPECT_TRUE(throws_with(
      [&] { hoifit::parse_npy(npy_bytes(header_for("<f4", shape), "1234"), "dims.npy"); },
      {"dims.npy", "too many dimensions (limit 64)"}));
}
