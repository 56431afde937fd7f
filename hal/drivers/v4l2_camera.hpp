// A V4L2 capture device (the wrist's UVC camera) as hal::Camera: YUYV 4:2:2 at the board's
// camera size, kBuffers memory-mapped buffers streaming, dequeued without blocking so the
// loop's tick never waits on the camera.
//
// capture() hands out the newest complete frame the device stamped at or after the first
// call of this request (the calls since the last frame it handed out): frames queued up
// meanwhile (the camera runs at its own rate while the arm moves) go back to the device
// unread, so the frame taken once the arm has stopped is not one exposed on the way. Until
// such a frame has come it says Err::busy (try again on a later tick). Stamps are the
// kernel's monotonic clock (UVC stamps a frame at its end, so its exposure may begin up to a
// frame interval before); a device with other stamps is taken at its newest frame. A frame the
// device flags as bad or delivers short (a truncated USB transfer) is given back and reported
// as Err::hardware with its byte count, like a dropped one; a gap in the device's sequence
// numbers counts as dropped frames. Nothing is allocated after open().
#pragma once
#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/camera.hpp"

namespace magpie::hal {

// The system calls the driver makes (open(2), ioctl(2), mmap(2)); tests stand a scripted
// device in for them.
class V4l2Device {
 public:
  virtual ~V4l2Device() = default;
  virtual int open(const char* path) = 0;                            // fd >= 0, or -errno
  virtual void close(int fd) = 0;
  virtual int ioctl(int fd, unsigned long request, void* arg) = 0;  // 0, or -errno
  virtual void* map(int fd, std::size_t length, std::int64_t offset) = 0;  // nullptr on failure
  virtual void unmap(void* addr, std::size_t length) = 0;
  virtual std::uint64_t monotonic_us() const = 0;  // CLOCK_MONOTONIC, the buffers' stamps
};

// The kernel's calls; opens non-blocking.
class SystemV4l2Device final : public V4l2Device {
 public:
  int open(const char* path) override;
  void close(int fd) override;
  int ioctl(int fd, unsigned long request, void* arg) override;
  void* map(int fd, std::size_t length, std::int64_t offset) override;
  void unmap(void* addr, std::size_t length) override;
  std::uint64_t monotonic_us() const override;
};

struct V4l2Counters {
  std::uint32_t frames = 0;    // handed out by capture()
  std::uint32_t skipped = 0;   // complete frames given back unread: older than the request, or a newer one had come
  std::uint32_t dropped = 0;   // missing from the device's sequence numbers
  std::uint32_t corrupt = 0;   // flagged bad or shorter than a frame
};

class V4l2Camera final : public Camera {
 public:
  static constexpr int kBuffers = 4;
  // `rgb` (width * height * 3 bytes of the model's size) holds the frame capture() returns.
  V4l2Camera(V4l2Device& device, const CameraModel& model, std::span<std::uint8_t> rgb)
      : dev_(device), model_(model), rgb_(rgb) {}
  ~V4l2Camera() override { close(); }
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  // Err::io: no such device; Err::hardware: not a streaming capture device, or it will not
  // give YUYV at the model's size, or too few buffers; Err::bad_argument: `rgb` too small.
  // On any error the device is closed again.
  Status open(const char* path);
  void close();
  bool is_open() const { return fd_ >= 0; }

  const CameraModel& model() const override { return model_; }
  Result<Frame> capture() override;
  const char* status_text() const override { return status_; }
  const V4l2Counters& counters() const { return counters_; }

 private:
  struct Mapped {
    void* addr = nullptr;
    std::size_t length = 0;
  };
  Status fail_open(Status why);
  int requeue(std::uint32_t index);
  void convert(const std::uint8_t* yuyv, Frame& f) const;

  V4l2Device& dev_;
  CameraModel model_;
  std::span<std::uint8_t> rgb_;
  int fd_ = -1;
  bool streaming_ = false;
  Mapped buffers_[kBuffers];
  int nbuffers_ = 0;
  std::uint32_t bytes_per_line_ = 0, frame_bytes_ = 0;
  bool asking_ = false;  // a request is open since asked_us_
  std::uint64_t asked_us_ = 0;
  bool have_seq_ = false;
  std::uint32_t last_seq_ = 0;
  V4l2Counters counters_;
  const char* status_ = "closed";
};

// YUYV 4:2:2 (BT.601, video range) to RGB, one row of `width` pixels (width even).
void yuyv_row_to_rgb(const std::uint8_t* yuyv, int width, std::uint8_t* rgb);

}  // namespace magpie::hal
