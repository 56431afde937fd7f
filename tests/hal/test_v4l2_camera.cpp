// The V4L2 camera driver against a scripted device that follows the kernel's buffer protocol
// (QUERYCAP, S_FMT, REQBUFS, QUERYBUF, QBUF/DQBUF, STREAMON/OFF): format negotiation, the
// frame it hands out after a request, stale, truncated and dropped frames, a lost device.
#include <catch2/catch.hpp>

#include <linux/videodev2.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <string>
#include <vector>

#include "hal/drivers/v4l2_camera.hpp"

using magpie::Err;
using magpie::hal::V4l2Camera;

namespace {

magpie::CameraModel small_model() {
  magpie::CameraModel m{};
  m.width = 64;
  m.height = 48;
  m.fx = m.fy = 60;
  m.cx = 32;
  m.cy = 24;
  return m;
}

// A capture device as the kernel presents one: buffers cycle between the driver's queue
// (QBUF), the device filling them (expose) and the done list (DQBUF).
class FakeDevice final : public magpie::hal::V4l2Device {
 public:
  // What the device is and offers.
  int open_error = 0;  // errno open() fails with
  std::uint32_t caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  std::uint32_t offer_w = 0, offer_h = 0;  // 0: what was asked
  std::uint32_t offer_fourcc = V4L2_PIX_FMT_YUYV;
  std::uint32_t grant_buffers = 4;
  int dqbuf_error = 0;  // errno DQBUF fails with (a lost device)
  std::uint32_t stamp_flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  std::uint64_t now = 1000;

  // What the driver did.
  bool opened = false, streaming = false;
  int mapped = 0;

  int open(const char*) override {
    if (open_error) return -open_error;
    opened = true;
    return 7;
  }
  void close(int) override { opened = false; }
  void* map(int, std::size_t length, std::int64_t offset) override {
    const auto i = static_cast<std::size_t>(offset / kStride);
    if (i >= buffers_.size() || length != buffers_[i].size()) return nullptr;
    ++mapped;
    return buffers_[i].data();
  }
  void unmap(void*, std::size_t) override { --mapped; }
  std::uint64_t monotonic_us() const override { return now; }

  int ioctl(int, unsigned long request, void* arg) override {
    switch (request) {
      case VIDIOC_QUERYCAP: {
        auto* c = static_cast<v4l2_capability*>(arg);
        c->capabilities = caps;
        return 0;
      }
      case VIDIOC_S_FMT: {
        auto& p = static_cast<v4l2_format*>(arg)->fmt.pix;
        if (offer_w) p.width = offer_w, p.height = offer_h;
        p.pixelformat = offer_fourcc;
        p.bytesperline = p.width * 2 + kPad;  // rows padded, as some drivers do
        p.sizeimage = p.bytesperline * p.height;
        frame_bytes_ = p.sizeimage;
        bpl_ = p.bytesperline;
        w_ = p.width;
        return 0;
      }
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        r->count = std::min(r->count, grant_buffers);
        buffers_.assign(r->count, std::vector<std::uint8_t>(frame_bytes_));
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= buffers_.size()) return -EINVAL;
        b->length = static_cast<std::uint32_t>(buffers_[b->index].size());
        b->m.offset = b->index * kStride;
        return 0;
      }
      case VIDIOC_QBUF: {
        const auto* b = static_cast<const v4l2_buffer*>(arg);
        if (b->index >= buffers_.size()) return -EINVAL;
        queued_.push_back(b->index);
        return 0;
      }
      case VIDIOC_DQBUF: {
        if (dqbuf_error) return -dqbuf_error;
        if (done_.empty()) return -EAGAIN;
        *static_cast<v4l2_buffer*>(arg) = done_.front();
        done_.pop_front();
        return 0;
      }
      case VIDIOC_STREAMON: streaming = true; return 0;
      case VIDIOC_STREAMOFF: streaming = false; return 0;
      default: return -ENOTTY;
    }
  }

  // The device finishes a frame now: every pixel's Y, U and V as given (or a Y ramp), into the
  // oldest queued buffer; with none queued the frame is lost (its sequence number skipped).
  void expose(int y, int u = 128, int v = 128, std::uint32_t bytes = 0, std::uint32_t flags = 0) {
    const std::uint32_t seq = seq_++;
    if (queued_.empty()) return;
    const std::uint32_t i = queued_.front();
    queued_.pop_front();
    std::vector<std::uint8_t>& buf = buffers_[i];
    for (std::size_t row = 0; row * bpl_ < buf.size(); ++row)
      for (std::uint32_t x = 0; x < w_; x += 2) {
        std::uint8_t* p = buf.data() + row * bpl_ + 2 * x;
        const int yy = y >= 0 ? y : static_cast<int>(16 + (x * 200) / w_);
        p[0] = p[2] = static_cast<std::uint8_t>(yy);
        p[1] = static_cast<std::uint8_t>(u);
        p[3] = static_cast<std::uint8_t>(v);
      }
    v4l2_buffer b{};
    b.index = i;
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.bytesused = bytes ? bytes : frame_bytes_;
    b.flags = flags | stamp_flags;
    b.sequence = seq;
    b.timestamp.tv_sec = static_cast<time_t>(now / 1000000);
    b.timestamp.tv_usec = static_cast<suseconds_t>(now % 1000000);
    done_.push_back(b);
  }
  std::size_t queued() const { return queued_.size(); }
  std::uint32_t frame_bytes() const { return frame_bytes_; }

 private:
  static constexpr std::int64_t kStride = 1 << 20;  // map offsets: buffer index times this
  static constexpr std::uint32_t kPad = 16;
  std::vector<std::vector<std::uint8_t>> buffers_;
  std::deque<std::uint32_t> queued_;
  std::deque<v4l2_buffer> done_;
  std::uint32_t frame_bytes_ = 0, bpl_ = 0, w_ = 0, seq_ = 0;
};

struct Rig {
  FakeDevice dev;
  std::vector<std::uint8_t> rgb = std::vector<std::uint8_t>(64 * 48 * 3);
  V4l2Camera cam{dev, small_model(), rgb};
};

}  // namespace

TEST_CASE("v4l2 camera: opens a YUYV stream at the board's size and converts it to RGB", "[v4l2]") {
  Rig r;
  REQUIRE(r.cam.open("/dev/video0").ok());
  CHECK(r.dev.streaming);
  CHECK(r.dev.mapped == 4);
  CHECK(r.dev.queued() == 4);
  CHECK(std::string(r.cam.status_text()) == "streaming");

  auto busy = r.cam.capture();  // asked at t = 1000 us, nothing exposed yet
  REQUIRE_FALSE(busy.ok());
  CHECK(busy.error().code == Err::busy);

  r.dev.now = 1033;
  r.dev.expose(235);  // white
  auto f = r.cam.capture();
  REQUIRE(f.ok());
  CHECK(f->width == 64);
  CHECK(f->height == 48);
  CHECK(f->stamp_us == 1033);
  CHECK(f->seq == 0);
  CHECK(f->blank);  // one colour all over: nothing to track
  for (int c = 0; c < 3; ++c) CHECK(f->rgb[(47 * 64 + 63) * 3 + c] == 255);
  CHECK(r.dev.queued() == 4);  // the buffer went back to the device

  // BT.601 video range: Y 16 is black; Y 82, Cb 90, Cr 240 is red.
  r.dev.now = 1066;
  r.dev.expose(82, 90, 240);
  f = r.cam.capture();
  REQUIRE(f.ok());
  CHECK(int(f->rgb[0]) >= 253);
  CHECK(int(f->rgb[1]) <= 2);
  CHECK(int(f->rgb[2]) <= 3);
  r.dev.now = 1100;
  r.dev.expose(-1);  // a ramp from black to bright grey across each row
  f = r.cam.capture();
  REQUIRE(f.ok());
  CHECK_FALSE(f->blank);
  CHECK(int(f->rgb[0]) == 0);
  CHECK(int(f->rgb[(10 * 64 + 62) * 3]) > 200);
  CHECK(r.cam.counters().frames == 3);
  CHECK(r.cam.counters().dropped == 0);
}

TEST_CASE("v4l2 camera: a frame stamped before the request is never handed out, and the newest wins", "[v4l2]") {
  Rig r;
  REQUIRE(r.cam.open("/dev/video0").ok());
  // The camera streamed while the arm moved: two frames wait, both older than the request.
  r.dev.now = 2000;
  r.dev.expose(-1);
  r.dev.now = 2033;
  r.dev.expose(-1);
  r.dev.now = 2050;  // the arm has stopped: the mission asks
  auto f = r.cam.capture();
  REQUIRE_FALSE(f.ok());
  CHECK(f.error().code == Err::busy);
  CHECK(r.cam.counters().skipped == 2);
  CHECK(r.dev.queued() == 4);
  // Two frames after the request before the next tick: the newer is handed out.
  r.dev.now = 2066;
  r.dev.expose(-1);
  r.dev.now = 2100;
  r.dev.expose(-1);
  f = r.cam.capture();
  REQUIRE(f.ok());
  CHECK(f->stamp_us == 2100);
  CHECK(f->seq == 3);
  CHECK(r.cam.counters().skipped == 3);
  CHECK(r.dev.queued() == 4);
}

TEST_CASE("v4l2 camera: truncated and flagged frames are errors, the buffers stay in use", "[v4l2]") {
  Rig r;
  REQUIRE(r.cam.open("/dev/video0").ok());
  r.dev.now = 3000;
  r.dev.expose(-1, 128, 128, r.dev.frame_bytes() / 2);  // a short USB transfer
  auto f = r.cam.capture();
  REQUIRE_FALSE(f.ok());
  CHECK(f.error().code == Err::hardware);
  const std::string why = f.error().text;
  CHECK(why.find("truncated frame (" + std::to_string(r.dev.frame_bytes() / 2) + " of " +
                 std::to_string(r.dev.frame_bytes()) + " bytes)") != std::string::npos);
  r.dev.now = 3033;
  r.dev.expose(-1, 128, 128, 0, V4L2_BUF_FLAG_ERROR);
  CHECK_FALSE(r.cam.capture().ok());
  CHECK(r.cam.counters().corrupt == 2);
  CHECK(r.dev.queued() == 4);  // both given back: the stream goes on
  r.dev.now = 3066;
  r.dev.expose(-1);
  f = r.cam.capture();
  REQUIRE(f.ok());
  CHECK(f->seq == 2);
}

TEST_CASE("v4l2 camera: frames lost for want of a buffer are counted as dropped", "[v4l2]") {
  Rig r;
  REQUIRE(r.cam.open("/dev/video0").ok());
  r.dev.now = 4000;
  REQUIRE_FALSE(r.cam.capture().ok());  // the request opens at 4000
  r.dev.now = 4033;
  r.dev.expose(-1);
  REQUIRE(r.cam.capture().ok());
  // Nobody dequeues for a while: four frames fill the buffers, three more find none. All
  // seven are older than the next request, so it waits for a new one.
  for (int i = 0; i < 7; ++i) r.dev.now += 33, r.dev.expose(-1);
  r.dev.now += 10;
  auto f = r.cam.capture();
  REQUIRE_FALSE(f.ok());
  CHECK(f.error().code == Err::busy);
  CHECK(r.cam.counters().skipped == 4);
  // The next one exposed, sequence 8, shows the three lost frames 5, 6 and 7.
  r.dev.now += 33;
  r.dev.expose(-1);
  f = r.cam.capture();
  REQUIRE(f.ok());
  CHECK(f->seq == 8);
  CHECK(r.cam.counters().dropped == 3);
}

TEST_CASE("v4l2 camera: a lost device is a hardware error and closing releases everything", "[v4l2]") {
  Rig r;
  REQUIRE(r.cam.open("/dev/video0").ok());
  r.dev.dqbuf_error = ENODEV;
  auto f = r.cam.capture();
  REQUIRE_FALSE(f.ok());
  CHECK(f.error().code == Err::hardware);
  CHECK(std::string(f.error().text).find("dequeue failed") != std::string::npos);
  CHECK(std::string(r.cam.status_text()) == "device lost");
  r.cam.close();
  CHECK_FALSE(r.dev.streaming);
  CHECK(r.dev.mapped == 0);
  CHECK_FALSE(r.dev.opened);
  f = r.cam.capture();
  REQUIRE_FALSE(f.ok());
  CHECK(std::string(f.error().text) == "camera not open");
}

TEST_CASE("v4l2 camera: devices that cannot give the board's stream are refused with the reason", "[v4l2]") {
  struct Case {
    const char* what;
    void (*setup)(FakeDevice&);
    Err code;
    const char* text;
  };
  const Case cases[] = {
      {"no device", [](FakeDevice& d) { d.open_error = ENOENT; }, Err::io, "No such file"},
      {"not a capture device", [](FakeDevice& d) { d.caps = V4L2_CAP_VIDEO_OUTPUT | V4L2_CAP_STREAMING; }, Err::hardware,
       "not a streaming capture device"},
      {"another size", [](FakeDevice& d) { d.offer_w = 1280, d.offer_h = 720; }, Err::hardware,
       "offers 1280x720 YUYV, the board needs 64x48 YUYV"},
      {"compressed only", [](FakeDevice& d) { d.offer_fourcc = V4L2_PIX_FMT_MJPEG; }, Err::hardware, "offers 64x48 MJPG"},
      {"one buffer", [](FakeDevice& d) { d.grant_buffers = 1; }, Err::hardware, "1 streaming buffers, at least 2"},
  };
  for (const Case& c : cases) {
    INFO(c.what);
    Rig r;
    c.setup(r.dev);
    const magpie::Status s = r.cam.open("/dev/video0");
    REQUIRE_FALSE(s.ok());
    CHECK(s.code() == c.code);
    CHECK(std::string(s.message()).find(c.text) != std::string::npos);
    CHECK_FALSE(r.cam.is_open());
    CHECK_FALSE(r.dev.opened);  // nothing left open or mapped
    CHECK(r.dev.mapped == 0);
  }
  // A frame buffer too small for the model is refused before the device is touched.
  FakeDevice dev;
  std::vector<std::uint8_t> small(100);
  V4l2Camera cam(dev, small_model(), small);
  const magpie::Status s = cam.open("/dev/video0");
  CHECK(s.code() == Err::bad_argument);
  CHECK_FALSE(dev.opened);
}
