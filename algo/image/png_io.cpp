#include "algo/image/png_io.hpp"

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <memory>

namespace magpie::img {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

struct PngErrorSink {
  char text[96] = "libpng error";
};

void on_png_error(png_structp png, png_const_charp msg) {
  auto* sink = static_cast<PngErrorSink*>(png_get_error_ptr(png));
  if (sink) std::snprintf(sink->text, sizeof sink->text, "%s", msg);
  png_longjmp(png, 1);
}
void on_png_warning(png_structp, png_const_charp) {}

}  // namespace

Result<Image8> read_png(const std::string& path, int want_channels) {
  if (want_channels != 1 && want_channels != 3)
    return Error::make(Err::bad_argument, "read_png: channels must be 1 or 3");
  FilePtr f(std::fopen(path.c_str(), "rb"));
  if (!f) return Error::make(Err::not_found, "cannot open image '%s'", path.c_str());
  unsigned char sig[8];
  if (std::fread(sig, 1, 8, f.get()) != 8 || png_sig_cmp(sig, 0, 8) != 0)
    return Error::make(Err::corrupt_data, "'%s' is not a PNG file", path.c_str());

  PngErrorSink sink;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &sink, on_png_error, on_png_warning);
  if (!png) return Error::make(Err::internal, "png_create_read_struct failed");
  png_infop info = png_create_info_struct(png);
  Image8 out;
  // Rows are decoded straight into `out`; nothing with a destructor is created after setjmp.
  std::vector<png_bytep> rows;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return Error::make(Err::corrupt_data, "corrupt PNG '%s': %s", path.c_str(), sink.text);
  }
  png_init_io(png, f.get());
  png_set_sig_bytes(png, 8);
  png_read_info(png, info);
  const png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  const int color = png_get_color_type(png, info);
  if (png_get_bit_depth(png, info) == 16) png_set_strip_16(png);
  if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(png, info) < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  png_set_strip_alpha(png);
  const bool src_gray = (color == PNG_COLOR_TYPE_GRAY || color == PNG_COLOR_TYPE_GRAY_ALPHA);
  if (want_channels == 3 && src_gray) png_set_gray_to_rgb(png);
  if (want_channels == 1 && !src_gray) png_set_rgb_to_gray_fixed(png, 1, -1, -1);
  png_read_update_info(png, info);
  if (png_get_channels(png, info) != want_channels) {
    png_destroy_read_struct(&png, &info, nullptr);
    return Error::make(Err::corrupt_data, "PNG '%s': unsupported colour layout", path.c_str());
  }
  out.width = static_cast<int>(w);
  out.height = static_cast<int>(h);
  out.channels = want_channels;
  out.pixels.resize(static_cast<std::size_t>(w) * h * want_channels);
  rows.resize(h);
  for (png_uint_32 y = 0; y < h; ++y) rows[y] = out.row(static_cast<int>(y));
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return out;
}

Status write_png(const std::string& path, const std::uint8_t* pixels, int width, int height, int channels) {
  if (width <= 0 || height <= 0 || (channels != 1 && channels != 3))
    return Error::make(Err::bad_argument, "write_png: bad image shape %dx%dx%d", width, height, channels);
  const std::string tmp = path + ".tmp";
  FilePtr f(std::fopen(tmp.c_str(), "wb"));
  if (!f) return Error::make(Err::io, "cannot write '%s'", tmp.c_str());
  PngErrorSink sink;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &sink, on_png_error, on_png_warning);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return Error::make(Err::io, "PNG write '%s' failed: %s", path.c_str(), sink.text);
  }
  png_init_io(png, f.get());
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8,
               channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 3);
  png_write_info(png, info);
  for (int y = 0; y < height; ++y)
    png_write_row(png, const_cast<png_bytep>(pixels + static_cast<std::size_t>(y) * width * channels));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  if (std::fflush(f.get()) != 0) return Error::make(Err::io, "flush '%s' failed", tmp.c_str());
  f.reset();
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return Error::make(Err::io, "rename to '%s' failed", path.c_str());
  return {};
}

}  // namespace magpie::img
