// The image implementation this build has (image.hpp).
#include "io/image.hpp"

#include "hoifit/error.hpp"

namespace hoifit::image {

const Codec& codec() {
#ifdef HOIFIT_WITH_OIIO
  return kOpenImageIO;
#else
  return kStb;
#endif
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
