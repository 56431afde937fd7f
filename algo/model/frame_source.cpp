#include "algo/model/frame_source.hpp"

#include <opencv2/imgproc.hpp>

#include "algo/image/png_io.hpp"

namespace magpie::model {

Result<Frame> frame_from_rgb(const std::uint8_t* rgb, int width, int height) {
  if (rgb == nullptr || width <= 0 || height <= 0)
    return Error::make(Err::bad_argument, "empty frame %dx%d", width, height);
  try {
    Frame f;
    cv::Mat wrap(height, width, CV_8UC3, const_cast<std::uint8_t*>(rgb));
    f.rgb = wrap.clone();
    cv::cvtColor(f.rgb, f.gray, cv::COLOR_RGB2GRAY);
    return f;
  } catch (const cv::Exception& e) {
    return Error::make(Err::internal, "frame conversion: %s", e.what());
  }
}

Result<Frame> FolderSource::load(int index) const {
  if (index < 0 || index >= count()) return Error::make(Err::out_of_range, "frame %d of %d", index, count());
  std::string path = dir_ + "/" + names_[static_cast<std::size_t>(index)];
  auto im = img::read_png(path, 3);
  if (!im) return im.error();
  return frame_from_rgb(im->pixels.data(), im->width, im->height);
}

Result<Frame> MemorySource::load(int index) const {
  if (index < 0 || index >= count()) return Error::make(Err::out_of_range, "frame %d of %d", index, count());
  return frames_[static_cast<std::size_t>(index)];
}

}  // namespace magpie::model
