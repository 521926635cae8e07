// hoifit: NumPy .npy files (format versions 1.0, 2.0 and 3.0).
//
// Reading accepts the dtypes bool, uint8, int32, int64, float32 and float64 in either byte
// order and either memory order; the result is always native-endian and C-ordered. Anything
// else (bad magic, a header that is not exactly numpy's dict literal, an unknown dtype,
// truncated or trailing data, a bool byte other than 0/1, a header over 64 KiB, more than
// 64 dimensions) throws Error (BadInput) with the message "<name>: <problem>".
//
// Writing produces format 1.0, little endian, C order, with the header padded to a multiple
// of 64 bytes: the same bytes numpy 1.24's np.save writes. The file is replaced atomically
// (write_file_atomic).
#pragma once
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace hoifit {

enum class Dtype { Bool, UInt8, Int32, Int64, Float32, Float64 };

std::string_view dtype_name(Dtype dtype);  // "bool", "uint8", ..., "float64"
std::size_t dtype_size(Dtype dtype);       // bytes per element

// The element types NpyArray::as converts to.
template <class T>
concept NpyElement =
    std::same_as<T, bool> || std::same_as<T, std::uint8_t> || std::same_as<T, std::int32_t> ||
    std::same_as<T, std::int64_t> || std::same_as<T, float> || std::same_as<T, double>;

struct NpyArray {
  std::vector<std::size_t> shape;   // empty for a 0-d array (one element)
  Dtype dtype = Dtype::Float64;     // the dtype stored in the file
  std::vector<std::uint8_t> bytes;  // size() elements of dtype, native-endian, C order
  std::string name;                 // the path or buffer name it was read from

  std::size_t size() const;  // number of elements: the product of shape

  // The elements converted to T, in C order (one memcpy when T is the stored type). A
  // conversion that would change a value throws Error (BadInput) naming `name` and the flat
  // index: an integer or bool target needs an integral value in its range (bool: 0 or 1),
  // a float32 target a value within float32's range (NaN and infinities pass through).
  // Integer to floating point is always allowed (int64 beyond 2^53 rounds). `bytes` not
  // matching shape and dtype is Error (Internal).
  template <NpyElement T>
  std::vector<T> as() const;
};

// Parses the bytes of a .npy file; `name` is used in error messages.
NpyArray parse_npy(std::string_view bytes, std::string_view name);
// Reads and parses a .npy file; error messages name `path`.
NpyArray read_npy(const std::filesystem::path& path);

// Throws unless arr.shape matches `expected`, where -1 matches any extent:
// "<name>: expected shape (6890, 2), found (6890, 3)" (a wildcard prints as *).
void expect_shape(const NpyArray& arr, const std::vector<std::int64_t>& expected,
                  std::string_view name);
// Throws "<name>: non-finite value at index i" (flat C-order index) for the first NaN or
// infinity; integer and bool arrays always pass.
void require_finite(const NpyArray& arr, std::string_view name);

// Writes the product-of-shape elements at `data` (C order) as a .npy file. `data` may be
// null when the shape has a zero extent. More than 64 dimensions, an element count that
// overflows, or null data for a non-empty shape is Error (Internal); failing to write is
// write_file_atomic's Error.
void write_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
               const bool* data);
void write_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
               const std::uint8_t* data);
void write_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
               const std::int32_t* data);
void write_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
               const std::int64_t* data);
void write_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
               const float* data);
void write_npy(const std::filesystem::path& path, const std::vector<std::size_t>& shape,
               const double* data);

}  // namespace hoifit
