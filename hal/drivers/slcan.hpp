// SLCAN: the Lawicel serial-line protocol of USB-CAN adapters, as a CanBus over a byte stream.
//
// Two roles over the same line format:
// - host: the robot's computer drives a USB-CAN adapter on a tty (sends C, S<n>, O at start);
// - adapter: the robot plays the adapter on a pty, so a host tool on a laptop (python-can's
//   `slcan` interface, say) joins the robot's bus as if through a USB-CAN dongle.
// Frames: `tIIILDD..` (11-bit), `TIIIIIIIILDD..` (29-bit), `rIIIL` / `RIIIIIIIIL` (remote),
// each ended by CR. Commands are acknowledged with CR, refused with BEL.
#pragma once
#include <cstddef>
#include <cstdint>

#include "hal/can.hpp"
#include "hal/drivers/can_queue.hpp"
#include "hal/serial.hpp"

namespace magpie::hal {

namespace slcan {
// 'T' + 8 id digits + dlc + 16 data digits + CR.
inline constexpr std::size_t kMaxFrameLine = 27;
// Writes f as one SLCAN line ending in CR; returns its length (<= kMaxFrameLine).
std::size_t encode(const CanFrame& f, char* out);
// Parses one frame line without its terminator (corrupt_data with the reason when malformed).
Result<CanFrame> decode(const char* line, std::size_t n);
}  // namespace slcan

enum class SlcanRole { host, adapter };

class SlcanBus : public CanBus {
 public:
  static constexpr int kTxQueue = 64;

  SlcanBus(SerialPort& port, SlcanRole role) : port_(port), role_(role) {}

  // Host role: close, set the bit rate (Lawicel S0..S8, 6 = 500 kbit/s) and open the adapter's
  // channel. Adapter role: nothing to do; the host opens the channel.
  Status start(int bitrate_code = 6);

  Status send(const CanFrame& f) override;
  Status subscribe(std::uint32_t filter, std::uint32_t mask, CanHandler handler, void* ctx) override;
  void run(int max_tx, int max_rx) override;
  CanCounters counters() const override { return counters_; }

  bool channel_open() const { return open_; }
  bool listen_only() const { return listen_only_; }
  int bitrate_code() const { return bitrate_code_; }  // -1 until set
  std::uint32_t refused_commands() const { return refused_; }

 private:
  static constexpr std::size_t kLineMax = 32;

  void read_lines(int max_rx);
  void on_line(const char* line, std::size_t n, int& frames_in);
  void adapter_command(const char* line, std::size_t n, int& frames_in);
  void host_reply(const char* line, std::size_t n, int& frames_in);
  bool take_frame(const char* line, std::size_t n);  // decode and deliver; false if malformed
  void reply(const char* text);  // queue bytes for the peer
  void acknowledge(bool ok) { reply(ok ? "\r" : "\a"); }
  void flush_output();

  SerialPort& port_;
  SlcanRole role_;
  bool open_ = false;
  bool listen_only_ = false;
  int bitrate_code_ = -1;
  std::uint32_t refused_ = 0;
  CanCounters counters_;

  CanFrameRing<kTxQueue> tx_;
  CanSubscribers subscribers_;

  char line_[kLineMax] = {};
  std::size_t line_len_ = 0;
  bool line_overflow_ = false;
  char in_[256] = {};  // bytes read but not yet parsed (a run stops after max_rx frames)
  std::size_t in_pos_ = 0, in_len_ = 0;
  char out_[1024] = {};  // bytes for the peer the port has not taken yet
  std::size_t out_len_ = 0;
};

}  // namespace magpie::hal
