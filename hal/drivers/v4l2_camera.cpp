#include "hal/drivers/v4l2_camera.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace magpie::hal {

int SystemV4l2Device::open(const char* path) {
  const int fd = ::open(path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
  return fd >= 0 ? fd : -errno;
}

void SystemV4l2Device::close(int fd) { ::close(fd); }

int SystemV4l2Device::ioctl(int fd, unsigned long request, void* arg) {
  int r;
  do r = ::ioctl(fd, request, arg);
  while (r < 0 && errno == EINTR);
  return r < 0 ? -errno : 0;
}

void* SystemV4l2Device::map(int fd, std::size_t length, std::int64_t offset) {
  void* p = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, static_cast<off_t>(offset));
  return p == MAP_FAILED ? nullptr : p;
}

void SystemV4l2Device::unmap(void* addr, std::size_t length) { ::munmap(addr, length); }

std::uint64_t SystemV4l2Device::monotonic_us() const {
  timespec t{};
  ::clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::uint64_t>(t.tv_sec) * 1000000u + static_cast<std::uint64_t>(t.tv_nsec) / 1000u;
}

namespace {

std::uint8_t clip(int v) { return static_cast<std::uint8_t>(std::clamp(v, 0, 255)); }

void fourcc_text(std::uint32_t f, char out[5]) {
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((f >> (8 * i)) & 0xff);
    out[i] = c >= 0x20 && c < 0x7f ? c : '?';
  }
  out[4] = '\0';
}

std::uint64_t stamp_us(const v4l2_buffer& b) {
  return static_cast<std::uint64_t>(b.timestamp.tv_sec) * 1000000u + static_cast<std::uint64_t>(b.timestamp.tv_usec);
}

}  // namespace

void yuyv_row_to_rgb(const std::uint8_t* yuyv, int width, std::uint8_t* rgb) {
  // Integer BT.601 with Y in [16, 235] and chroma in [16, 240] (what UVC cameras send):
  // 298 = 255/219 * 256, 409/208 and 100/516 the chroma weights times 256.
  for (int x = 0; x < width; x += 2, yuyv += 4, rgb += 6) {
    const int d = yuyv[1] - 128, e = yuyv[3] - 128;
    const int r = 409 * e + 128, g = -100 * d - 208 * e + 128, b = 516 * d + 128;
    for (int k = 0; k < 2; ++k) {
      const int c = 298 * (yuyv[2 * k] - 16);
      rgb[3 * k + 0] = clip((c + r) >> 8);
      rgb[3 * k + 1] = clip((c + g) >> 8);
      rgb[3 * k + 2] = clip((c + b) >> 8);
    }
  }
}

Status V4l2Camera::fail_open(Status why) {
  close();
  status_ = "open failed";
  return why;
}

Status V4l2Camera::open(const char* path) {
  if (fd_ >= 0) return Error::make(Err::busy, "camera: already open");
  const std::size_t need = static_cast<std::size_t>(model_.width) * model_.height * 3;
  if (model_.width <= 0 || model_.height <= 0 || model_.width % 2 != 0 || rgb_.size() < need)
    return Error::make(Err::bad_argument, "camera: %dx%d needs an even width and %zu bytes of frame buffer (have %zu)",
                       model_.width, model_.height, need, rgb_.size());
  const int fd = dev_.open(path);
  if (fd < 0) return Error::make(Err::io, "camera %s: %s", path, std::strerror(-fd));
  fd_ = fd;

  v4l2_capability cap{};
  if (int e = dev_.ioctl(fd_, VIDIOC_QUERYCAP, &cap); e < 0)
    return fail_open(Error::make(Err::hardware, "camera %s: not a V4L2 device (%s)", path, std::strerror(-e)));
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING))
    return fail_open(Error::make(Err::hardware, "camera %s: not a streaming capture device (caps 0x%08x)", path, caps));

  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = static_cast<std::uint32_t>(model_.width);
  fmt.fmt.pix.height = static_cast<std::uint32_t>(model_.height);
  fmt.fmt.pix.pixelformat = V4L2_PIX_FMT_YUYV;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (int e = dev_.ioctl(fd_, VIDIOC_S_FMT, &fmt); e < 0)
    return fail_open(Error::make(Err::hardware, "camera %s: format refused (%s)", path, std::strerror(-e)));
  // The driver answers with what it will really send: the intrinsics are for one size only.
  const v4l2_pix_format& px = fmt.fmt.pix;
  if (static_cast<int>(px.width) != model_.width ||
      static_cast<int>(px.height) != model_.height || px.pixelformat != V4L2_PIX_FMT_YUYV) {
    char got[5];
    fourcc_text(px.pixelformat, got);
    return fail_open(Error::make(Err::hardware, "camera %s: offers %ux%u %s, the board needs %dx%d YUYV", path, px.width,
                                 px.height, got, model_.width, model_.height));
  }
  bytes_per_line_ = std::max<std::uint32_t>(px.bytesperline, 2u * px.width);
  frame_bytes_ = bytes_per_line_ * px.height;

  v4l2_requestbuffers req{};
  req.count = kBuffers;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (int e = dev_.ioctl(fd_, VIDIOC_REQBUFS, &req); e < 0)
    return fail_open(Error::make(Err::hardware, "camera %s: no streaming buffers (%s)", path, std::strerror(-e)));
  if (req.count < 2)
    return fail_open(Error::make(Err::hardware, "camera %s: %u streaming buffers, at least 2 needed", path, req.count));
  nbuffers_ = static_cast<int>(std::min<std::uint32_t>(req.count, kBuffers));
  for (int i = 0; i < nbuffers_; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = static_cast<std::uint32_t>(i);
    if (int e = dev_.ioctl(fd_, VIDIOC_QUERYBUF, &b); e < 0)
      return fail_open(Error::make(Err::hardware, "camera %s: buffer %d: %s", path, i, std::strerror(-e)));
    if (b.length < frame_bytes_)
      return fail_open(Error::make(Err::hardware, "camera %s: buffer %d holds %u bytes, a frame is %u", path, i, b.length,
                                   frame_bytes_));
    void* p = dev_.map(fd_, b.length, b.m.offset);
    if (p == nullptr) return fail_open(Error::make(Err::hardware, "camera %s: cannot map buffer %d", path, i));
    buffers_[i] = {p, b.length};
    if (int e = requeue(b.index); e < 0)
      return fail_open(Error::make(Err::hardware, "camera %s: queue buffer %d: %s", path, i, std::strerror(-e)));
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (int e = dev_.ioctl(fd_, VIDIOC_STREAMON, &type); e < 0)
    return fail_open(Error::make(Err::hardware, "camera %s: stream on: %s", path, std::strerror(-e)));
  streaming_ = true;
  have_seq_ = false;
  asking_ = false;
  status_ = "streaming";
  return {};
}

void V4l2Camera::close() {
  if (fd_ < 0) return;
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    dev_.ioctl(fd_, VIDIOC_STREAMOFF, &type);
    streaming_ = false;
  }
  for (int i = 0; i < nbuffers_; ++i)
    if (buffers_[i].addr != nullptr) dev_.unmap(buffers_[i].addr, buffers_[i].length);
  for (Mapped& m : buffers_) m = {};
  nbuffers_ = 0;
  dev_.close(fd_);
  fd_ = -1;
  status_ = "closed";
}

int V4l2Camera::requeue(std::uint32_t index) {
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  b.index = index;
  return dev_.ioctl(fd_, VIDIOC_QBUF, &b);
}

Result<Frame> V4l2Camera::capture() {
  if (fd_ < 0 || !streaming_) return Error::make(Err::hardware, "camera not open");
  if (!asking_) asking_ = true, asked_us_ = dev_.monotonic_us();
  // Drain what the device has finished: keep the newest good frame, give back the rest.
  bool have = false, bad = false;
  v4l2_buffer newest{};
  std::uint32_t bad_bytes = 0;
  for (int n = 0; n < nbuffers_; ++n) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    const int e = dev_.ioctl(fd_, VIDIOC_DQBUF, &b);
    if (e == -EAGAIN) break;
    if (e < 0) {
      if (have) requeue(newest.index);
      status_ = "device lost";
      return Error::make(Err::hardware, "camera: dequeue failed (%s)", std::strerror(-e));
    }
    if (b.index >= static_cast<std::uint32_t>(nbuffers_)) {
      status_ = "device lost";
      return Error::make(Err::hardware, "camera: the device returned buffer %u of %d", b.index, nbuffers_);
    }
    if (have_seq_ && b.sequence > last_seq_ + 1) counters_.dropped += b.sequence - last_seq_ - 1;
    if (!have_seq_ || b.sequence > last_seq_) last_seq_ = b.sequence;
    have_seq_ = true;
    if ((b.flags & V4L2_BUF_FLAG_ERROR) || b.bytesused < frame_bytes_) {
      ++counters_.corrupt;
      bad = true;
      bad_bytes = b.bytesused;
      requeue(b.index);
      continue;
    }
    const bool monotonic = (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
    if (monotonic && stamp_us(b) < asked_us_) {  // exposed before it was asked for
      ++counters_.skipped;
      requeue(b.index);
      continue;
    }
    if (have) {
      ++counters_.skipped;
      requeue(newest.index);
    }
    newest = b;
    have = true;
  }
  if (!have) {
    if (bad) {
      status_ = "truncated frame";
      return Error::make(Err::hardware, "camera: truncated frame (%u of %u bytes)", bad_bytes, frame_bytes_);
    }
    return Error::make(Err::busy, "camera: no new frame yet");
  }
  Frame f;
  convert(static_cast<const std::uint8_t*>(buffers_[newest.index].addr), f);
  const int e = requeue(newest.index);
  f.stamp_us = stamp_us(newest);
  f.seq = newest.sequence;
  asking_ = false;
  ++counters_.frames;
  status_ = e < 0 ? "requeue failed" : f.blank ? "blank frames" : "streaming";
  return f;
}

void V4l2Camera::convert(const std::uint8_t* yuyv, Frame& f) const {
  const int w = model_.width, h = model_.height;
  int lo = 255, hi = 0;
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* row = yuyv + static_cast<std::size_t>(y) * bytes_per_line_;
    yuyv_row_to_rgb(row, w, rgb_.data() + static_cast<std::size_t>(y) * w * 3);
    if (y % 8 == 0)
      for (int x = 0; x < w; x += 8) lo = std::min<int>(lo, row[2 * x]), hi = std::max<int>(hi, row[2 * x]);
  }
  f.rgb = rgb_.data();
  f.width = w;
  f.height = h;
  // A covered lens or a camera sending a test colour: nothing to track in it.
  f.blank = hi - lo < 4;
}

}  // namespace magpie::hal
