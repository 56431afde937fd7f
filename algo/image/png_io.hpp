// PNG read/write through libpng (OpenCV's static imgcodecs would drag in GDAL and OpenEXR).
// Images are 8-bit, interleaved, row-major, tightly packed.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "algo/core/result.hpp"

namespace magpie::img {

struct Image8 {
  int width = 0, height = 0, channels = 0;  // channels: 1 (gray) or 3 (RGB)
  std::vector<std::uint8_t> pixels;          // width*height*channels
  std::uint8_t* row(int y) { return pixels.data() + static_cast<std::size_t>(y) * width * channels; }
  const std::uint8_t* row(int y) const { return pixels.data() + static_cast<std::size_t>(y) * width * channels; }
};

// Reads any PNG (gray, RGB, RGBA, palette, 16-bit) and converts to 8-bit RGB (channels = 3)
// or gray (channels = 1) as asked. A truncated or corrupt file gives Err::corrupt_data.
Result<Image8> read_png(const std::string& path, int want_channels = 3);

Status write_png(const std::string& path, const std::uint8_t* pixels, int width, int height, int channels);
inline Status write_png(const std::string& path, const Image8& im) {
  return write_png(path, im.pixels.data(), im.width, im.height, im.channels);
}

}  // namespace magpie::img
