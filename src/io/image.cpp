// The image implementation this build has (image.hpp).
#include "io/image.hpp"

#include "hoifit/error.hpp"

namespace hoifit::image {

#ifdef HOIFIT_WITH_OIIO
namespace impl = oiio;
const char* const kImageBackend = "OpenImageIO";
#else
namespace impl = stb;
const char* const kImageBackend = "stb_image";
#endif

Pixels read_header(const std::filesystem::path& path) { return impl::read_header(path); }
Pixels read_u8(const std::filesystem::path& path) { return impl::read_u8(path); }
Pixels read_first_channel(const std::filesystem::path& path) {
  return impl::read_first_channel(path);
}
void write_jpeg(const std::filesystem::path& path, int width, int height,
                const std::vector<std::uint8_t>& rgb) {
  impl::write_jpeg(path, width, height, rgb);
}

void check_size(const std::filesystem::path& path, int width, int height, int depth,
                int channels) {
  if (width < 1 || height < 1 || width > kMaxSide || height > kMaxSide || depth != 1 ||
      channels < 1) {
    throw bad_input(path.string() + ": image size " + std::to_string(width) + "x" +
                    std::to_string(height) + "x" + std::to_string(depth) + " with " +
                    std::to_string(channels) + " channels is outside 1..32768 (2D)");
  }
}

}  // namespace hoifit::image
