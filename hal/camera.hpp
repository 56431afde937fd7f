#pragma once
#include <cstdint>

#include "algo/core/result.hpp"
#include "algo/core/robot_model.hpp"

namespace magpie::hal {

// A frame points into the camera's own preallocated buffer; valid until the next capture().
struct Frame {
  const std::uint8_t* rgb = nullptr;  // width*height*3, row-major
  int width = 0, height = 0;
  std::uint64_t stamp_us = 0;
  std::uint32_t seq = 0;
  bool blank = false;  // true when the device delivered no real image content
};

class Camera {
 public:
  virtual ~Camera() = default;
  virtual const CameraModel& model() const = 0;
  // Err::hardware when a frame is dropped or arrives damaged; Err::busy when a streaming camera
  // has not yet exposed a frame since it was asked (try again on a later tick); never a stale
  // frame passed off as new.
  virtual Result<Frame> capture() = 0;
  virtual const char* status_text() const = 0;
};

}  // namespace magpie::hal
