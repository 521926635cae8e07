// Image files, behind one small interface with two implementations: OpenImageIO
// (image_oiio.cpp; every format it reads, the default build) and stb_image /
// stb_image_write (image_stb.cpp; JPEG, PNG, BMP, TGA, GIF, PNM, PSD, HDR: the portable
// build, HOIFIT_PORTABLE, which needs no OpenImageIO). codec() is the one built. Both read the same
// pixels from lossless files (VideoImages tests).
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

// One implementation: its functions, each throwing Error (BadInput) naming the file:
// "<path>: cannot open image (...)", "<path>: image size WxHxD with C channels is outside
// 1..32768 (2D)", "<path>: cannot read image (...)", "<path>: cannot write JPEG (...)".
struct Codec {
  const char* name;  // "OpenImageIO" or "stb_image"
  // The header only (u8 and f32 empty).
  Pixels (*read_header)(const std::filesystem::path& path);
  // All channels as 8-bit values (16-bit and float files scaled to 0..255 as the library
  // does).
  Pixels (*read_u8)(const std::filesystem::path& path);
  // Channel 0 as float, with its nonzero values kept nonzero (for masks).
  Pixels (*read_first_channel)(const std::filesystem::path& path);
  // An 8-bit RGB JPEG at quality 92 at `path` (not atomic: write_jpeg_atomic in the callers
  // writes a temporary file with this and renames it).
  void (*write_jpeg)(const std::filesystem::path& path, int width, int height,
                     const std::vector<std::uint8_t>& rgb);
};

// stb_image's, in every build (the tests compare it with OpenImageIO's).
extern const Codec kStb;
// OpenImageIO's: defined in the default build only (image_oiio.cpp; not in the portable
// build, HOIFIT_WITH_OIIO unset).
extern const Codec kOpenImageIO;
// The one this build reads and writes with.
const Codec& codec();

inline Pixels read_header(const std::filesystem::path& path) { return codec().read_header(path); }
inline Pixels read_u8(const std::filesystem::path& path) { return codec().read_u8(path); }
inline Pixels read_first_channel(const std::filesystem::path& path) {
  return codec().read_first_channel(path);
}
inline void write_jpeg(const std::filesystem::path& path, int width, int height,
                       const std::vector<std::uint8_t>& rgb) {
  codec().write_jpeg(path, width, height, rgb);
}

// "<path>: image size ... is outside 1..32768 (2D)" unless the size is within it.
void check_size(const std::filesystem::path& path, int width, int height, int depth, int channels);

}  // namespace hoifit::image
