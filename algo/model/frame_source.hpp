// Where the modeling pipeline gets its images. The pipeline keeps only features in memory;
// pixels are asked for again when the dense stage needs a pair, so 134 VGA frames never have
// to sit in the modeling arena at once. On the robot the camera frames are kept in storage;
// in host tools they are the PNG files of a folder.
#pragma once
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "algo/core/result.hpp"
#include "algo/model/par_file.hpp"

namespace magpie::model {

struct Frame {
  cv::Mat gray;  // CV_8UC1
  cv::Mat rgb;   // CV_8UC3 (R, G, B order)
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual int count() const = 0;
  virtual Result<Frame> load(int index) const = 0;
  // Whether frame `index` can still be loaded once tracked: a bounded store may keep only a
  // subset of a long stream for the dense stage.
  virtual bool keeps(int index) const {
    (void)index;
    return true;
  }
};

// PNG files named by a par file's image names, inside `dir`.
class FolderSource final : public FrameSource {
 public:
  FolderSource(std::string dir, std::vector<std::string> names) : dir_(std::move(dir)), names_(std::move(names)) {}
  int count() const override { return static_cast<int>(names_.size()); }
  Result<Frame> load(int index) const override;

 private:
  std::string dir_;
  std::vector<std::string> names_;
};

// Frames already in memory (tests, the firmware job fed by the camera).
class MemorySource final : public FrameSource {
 public:
  void add(Frame f) { frames_.push_back(std::move(f)); }
  int count() const override { return static_cast<int>(frames_.size()); }
  Result<Frame> load(int index) const override;

 private:
  std::vector<Frame> frames_;
};

// Builds a Frame (gray + rgb) from interleaved RGB pixels.
Result<Frame> frame_from_rgb(const std::uint8_t* rgb, int width, int height);

}  // namespace magpie::model
