// Image files through stb_image and stb_image_write (image.hpp): the portable build's, and
// compared with OpenImageIO's in the tests of the default build.
#include <cstdio>
#include <memory>

#include "hoifit/error.hpp"
#include "io/image.hpp"

// Private copies (render_draw.cpp has its own of stb_image_write, without stdio).
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_FAILURE_USERMSG
#include <stb/stb_image.h>
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>

namespace hoifit::image {
namespace {

using File = std::unique_ptr<FILE, int (*)(FILE*)>;

std::string reason() {
  const char* r = stbi_failure_reason();
  return r != nullptr && *r != '\0' ? r : "unknown error";
}

File open_file(const std::filesystem::path& path) {
  File f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw bad_input(path.string() + ": cannot open image (no such file or unreadable)");
  return f;
}

// The header of an open file (its position kept).
Pixels header(FILE* f, const std::filesystem::path& path) {
  Pixels p;
  if (stbi_info_from_file(f, &p.width, &p.height, &p.channels) == 0) {
    throw bad_input(path.string() + ": cannot open image (" + reason() + ")");
  }
  check_size(path, p.width, p.height, 1, p.channels);
  return p;
}

template <typename T>
std::unique_ptr<T, void (*)(void*)> owned(T* data) {
  return {data, &stbi_image_free};
}

Pixels file_header(const std::filesystem::path& path) {
  const File f = open_file(path);
  return header(f.get(), path);
}

Pixels file_u8(const std::filesystem::path& path) {
  const File f = open_file(path);
  Pixels p = header(f.get(), path);
  int w = 0, h = 0, c = 0;
  const auto data = owned(stbi_load_from_file(f.get(), &w, &h, &c, 0));
  if (!data || w != p.width || h != p.height || c != p.channels) {
    throw bad_input(path.string() + ": cannot read image (" + reason() + ")");
  }
  p.u8.assign(data.get(), data.get() + std::size_t(w) * std::size_t(h) * std::size_t(c));
  return p;
}

Pixels file_first_channel(const std::filesystem::path& path) {
  const File f = open_file(path);
  Pixels p = header(f.get(), path);
  const std::size_t n = std::size_t(p.width) * std::size_t(p.height);
  p.f32.resize(n);
  int w = 0, h = 0, c = 0;
  auto check = [&](const void* data) {
    if (data == nullptr || w != p.width || h != p.height || c != p.channels) {
      throw bad_input(path.string() + ": cannot read image (" + reason() + ")");
    }
  };
  if (stbi_is_hdr_from_file(f.get())) {
    const auto data = owned(stbi_loadf_from_file(f.get(), &w, &h, &c, 0));
    check(data.get());
    for (std::size_t i = 0; i < n; ++i) p.f32[i] = data.get()[i * std::size_t(c)];
  } else if (stbi_is_16_bit_from_file(f.get())) {
    const auto data = owned(stbi_load_from_file_16(f.get(), &w, &h, &c, 0));
    check(data.get());
    for (std::size_t i = 0; i < n; ++i) p.f32[i] = data.get()[i * std::size_t(c)] / 65535.0f;
  } else {
    const auto data = owned(stbi_load_from_file(f.get(), &w, &h, &c, 0));
    check(data.get());
    for (std::size_t i = 0; i < n; ++i) p.f32[i] = data.get()[i * std::size_t(c)] / 255.0f;
  }
  return p;
}

void file_jpeg(const std::filesystem::path& path, int width, int height,
               const std::vector<std::uint8_t>& rgb) {
  if (rgb.size() != std::size_t(width) * std::size_t(height) * 3 ||
      stbi_write_jpg(path.c_str(), width, height, 3, rgb.data(), 92) == 0) {
    throw bad_input(path.string() + ": cannot write JPEG");
  }
}

}  // namespace

const Codec kStb = {"stb_image", file_header, file_u8, file_first_channel, file_jpeg};

}  // namespace hoifit::image
