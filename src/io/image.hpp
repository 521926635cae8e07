// Image files, behind one small interface with two implementations: OpenImageIO
// (image_oiio.cpp; every format it reads, the default build) and stb_image /
// stb_image_write (image_stb.cpp; JPEG, PNG, BMP, TGA, GIF, PNM, PSD, HDR: the portable
// build, HOIFIT_PORTABLE, which needs no OpenImageIO). image.cpp dispatches to the one
// built (kImageBackend). Both read the same pixels from lossless files (VideoImages tests).
#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace hoifit::image {

inline constexpr int kMaxSide = 32768;

struct Pixels {
  int width = 0, height = 0, channels = 0;  // the file's channels
  std::vector<std::uint8_t> u8;             // read_u8: width x height x channels
  std::vector<float> f32;                   // read_first_channel: width x height
};

// Each throws Error (BadInput) naming the file: "<path>: cannot open image (...)",
// "<path>: image size WxHxD with C channels is outside 1..32768 (2D)", "<path>: cannot read
// image (...)".
// The header only (u8 and f32 empty).
Pixels read_header(const std::filesystem::path& path);
// All channels as 8-bit values (16-bit and float files scaled to 0..255 as the library does).
Pixels read_u8(const std::filesystem::path& path);
// Channel 0 as float, with its nonzero values kept nonzero (for masks).
Pixels read_first_channel(const std::filesystem::path& path);
// An 8-bit RGB JPEG at quality 92 at `path` (not atomic: write_jpeg_atomic in the callers
// writes a temporary file with this and renames it). Throws Error (BadInput) naming it.
void write_jpeg(const std::filesystem::path& path, int width, int height,
                const std::vector<std::uint8_t>& rgb);

// Which implementation is built: "OpenImageIO" or "stb_image".
extern const char* const kImageBackend;

// The two implementations, for the tests that compare them (image_oiio only in the default
// build, HOIFIT_WITH_OIIO).
namespace stb {
Pixels read_header(const std::filesystem::path& path);
Pixels read_u8(const std::filesystem::path& path);
Pixels read_first_channel(const std::filesystem::path& path);
void write_jpeg(const std::filesystem::path& path, int width, int height,
                const std::vector<std::uint8_t>& rgb);
}  // namespace stb
namespace oiio {
Pixels read_header(const std::filesystem::path& path);
Pixels read_u8(const std::filesystem::path& path);
Pixels read_first_channel(const std::filesystem::path& path);
void write_jpeg(const std::filesystem::path& path, int width, int height,
                const std::vector<std::uint8_t>& rgb);
}  // namespace oiio

// "<path>: image size ... is outside 1..32768 (2D)" unless the size is within it.
void check_size(const std::filesystem::path& path, int width, int height, int depth, int channels);

}  // namespace hoifit::image
