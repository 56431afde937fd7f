#include "hal/drivers/slcan.hpp"

#include <cstdio>
#include <cstring>

namespace magpie::hal {

namespace slcan {
namespace {

constexpr char kHex[] = "0123456789ABCDEF";

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

// Reads `digits` hex digits at s; false if any is not a hex digit.
bool parse_hex(const char* s, int digits, std::uint32_t& out) {
  std::uint32_t v = 0;
  for (int i = 0; i < digits; ++i) {
    const int h = hex_value(s[i]);
    if (h < 0) return false;
    v = (v << 4) | static_cast<std::uint32_t>(h);
  }
  out = v;
  return true;
}

void put_hex(char*& p, std::uint32_t v, int digits) {
  for (int i = digits - 1; i >= 0; --i) *p++ = kHex[(v >> (4 * i)) & 0xF];
}

}  // namespace

std::size_t encode(const CanFrame& f, char* out) {
  char* p = out;
  *p++ = f.extended ? (f.rtr ? 'R' : 'T') : (f.rtr ? 'r' : 't');
  put_hex(p, f.extended ? (f.id & 0x1FFFFFFFu) : (f.id & 0x7FFu), f.extended ? 8 : 3);
  const int dlc = f.dlc > 8 ? 8 : f.dlc;
  *p++ = static_cast<char>('0' + dlc);
  if (!f.rtr)
    for (int i = 0; i < dlc; ++i) put_hex(p, f.data[i], 2);
  *p++ = '\r';
  return static_cast<std::size_t>(p - out);
}

Result<CanFrame> decode(const char* line, std::size_t n) {
  if (n == 0) return Error::make(Err::corrupt_data, "slcan: empty frame line");
  CanFrame f;
  const char kind = line[0];
  if (kind != 't' && kind != 'T' && kind != 'r' && kind != 'R')
    return Error::make(Err::corrupt_data, "slcan: '%c' is not a frame", kind);
  f.extended = kind == 'T' || kind == 'R';
  f.rtr = kind == 'r' || kind == 'R';
  const int id_digits = f.extended ? 8 : 3;
  if (n < static_cast<std::size_t>(1 + id_digits + 1))
    return Error::make(Err::corrupt_data, "slcan: frame line of %zu bytes is too short", n);
  if (!parse_hex(line + 1, id_digits, f.id)) return Error::make(Err::corrupt_data, "slcan: bad id digits");
  if (f.id > (f.extended ? 0x1FFFFFFFu : 0x7FFu))
    return Error::make(Err::corrupt_data, "slcan: id 0x%X out of range", static_cast<unsigned>(f.id));
  const char d = line[1 + id_digits];
  if (d < '0' || d > '8') return Error::make(Err::corrupt_data, "slcan: dlc '%c' is not 0-8", d);
  f.dlc = static_cast<std::uint8_t>(d - '0');
  const std::size_t data_at = 2 + static_cast<std::size_t>(id_digits);
  const std::size_t want = data_at + (f.rtr ? 0u : 2u * f.dlc);
  if (n != want)
    return Error::make(Err::corrupt_data, "slcan: frame line of %zu bytes, dlc %d needs %zu", n, f.dlc, want);
  for (int i = 0; i < (f.rtr ? 0 : f.dlc); ++i) {
    std::uint32_t b = 0;
    if (!parse_hex(line + data_at + 2 * i, 2, b)) return Error::make(Err::corrupt_data, "slcan: bad data digits");
    f.data[i] = static_cast<std::uint8_t>(b);
  }
  return f;
}

}  // namespace slcan

Status SlcanBus::start(int bitrate_code) {
  if (bitrate_code < 0 || bitrate_code > 8)
    return Error::make(Err::out_of_range, "slcan: bit rate code S%d is not S0-S8", bitrate_code);
  if (role_ == SlcanRole::adapter) return {};
  char cmd[16];
  std::snprintf(cmd, sizeof cmd, "C\rS%d\rO\r", bitrate_code);
  reply(cmd);
  flush_output();
  bitrate_code_ = bitrate_code;
  open_ = true;
  return {};
}

Status SlcanBus::send(const CanFrame& f) { return queue_frame(tx_, f, "slcan"); }

Status SlcanBus::subscribe(std::uint32_t filter, std::uint32_t mask, CanHandler handler, void* ctx) {
  return subscribers_.add(filter, mask, handler, ctx);
}

void SlcanBus::run(int max_tx, int max_rx) {
  flush_output();
  read_lines(max_rx);
  // A closed adapter puts nothing on the bus: what the robot sends then is lost, and counted.
  for (int i = 0; i < max_tx && !tx_.empty(); ++i) {
    if (sizeof out_ - out_len_ < slcan::kMaxFrameLine) break;  // the port is behind; keep the rest
    if (open_) {
      out_len_ += slcan::encode(tx_.front(), out_ + out_len_);
      ++counters_.tx;
    } else {
      ++counters_.tx_dropped;
    }
    tx_.pop();
  }
  flush_output();
}

void SlcanBus::read_lines(int max_rx) {
  int frames_in = 0;
  while (frames_in < max_rx) {
    if (in_pos_ == in_len_) {
      auto r = port_.read(in_, sizeof in_);
      if (!r) {
        ++counters_.errors;
        return;
      }
      if (*r == 0) return;
      in_pos_ = 0;
      in_len_ = *r;
    }
    const char c = in_[in_pos_++];
    const bool bell = c == '\a';
    if (c == '\r' || bell) {
      if (line_overflow_) {
        ++counters_.errors;
        if (role_ == SlcanRole::adapter) acknowledge(false);
      } else if (line_len_ > 0 || bell) {
        if (bell && role_ == SlcanRole::host) {
          ++refused_;  // the adapter refused a command or a frame
        } else {
          on_line(line_, line_len_, frames_in);
        }
      } else if (role_ == SlcanRole::adapter) {
        acknowledge(true);  // an empty command: adapters answer CR, hosts use it to resync
      }
      line_len_ = 0;
      line_overflow_ = false;
    } else if (c == '\n') {
      continue;  // terminals send CR LF
    } else if (line_len_ < kLineMax) {
      line_[line_len_++] = c;
    } else {
      line_overflow_ = true;
    }
  }
}

void SlcanBus::on_line(const char* line, std::size_t n, int& frames_in) {
  if (role_ == SlcanRole::adapter)
    adapter_command(line, n, frames_in);
  else
    host_reply(line, n, frames_in);
}

void SlcanBus::adapter_command(const char* line, std::size_t n, int& frames_in) {
  const char cmd = line[0];
  switch (cmd) {
    case 't':
    case 'T':
    case 'r':
    case 'R': {
      if (!open_ || listen_only_) {
        ++refused_;
        ++counters_.rx_dropped;
        acknowledge(false);
        return;
      }
      if (!take_frame(line, n)) {
        acknowledge(false);
        return;
      }
      ++frames_in;
      reply(cmd == 't' || cmd == 'r' ? "z\r" : "Z\r");
      return;
    }
    case 'O':
    case 'L':
      // python-can sends O twice (once after the bit rate, once more on open): both are fine.
      open_ = true;
      listen_only_ = cmd == 'L';
      acknowledge(true);
      return;
    case 'C':
      open_ = false;
      listen_only_ = false;
      acknowledge(true);
      return;
    case 'S':
      if (n == 2 && line[1] >= '0' && line[1] <= '8' && !open_) {
        bitrate_code_ = line[1] - '0';
        acknowledge(true);
        return;
      }
      break;
    case 'V':
      if (n == 1) return reply("V1013\r");
      break;
    case 'v':
      if (n == 1) return reply("v1013\r");
      break;
    case 'N':
      if (n == 1) return reply("NMGP1\r");
      break;
    case 'F':
      if (n == 1) {
        // Status flags: bit 0 receive queue full, bit 1 transmit queue full, bit 3 overrun.
        const unsigned flags = (tx_.full() ? 0x02u : 0u) | (counters_.rx_dropped ? 0x08u : 0u);
        char out[8];
        std::snprintf(out, sizeof out, "F%02X\r", flags);
        return reply(out);
      }
      break;
    case 'Z':
      if (n == 2 && line[1] == '0') return acknowledge(true);  // no timestamps: Z1 is refused
      break;
    default:
      break;
  }
  ++refused_;
  acknowledge(false);
}

void SlcanBus::host_reply(const char* line, std::size_t n, int& frames_in) {
  const char c = line[0];
  if (c == 't' || c == 'T' || c == 'r' || c == 'R') {
    if (take_frame(line, n)) ++frames_in;
  }
  // z / Z (frame sent), V / N (version, serial number), F (flags): nothing to act on.
}

bool SlcanBus::take_frame(const char* line, std::size_t n) {
  auto f = slcan::decode(line, n);
  if (!f) {
    ++counters_.errors;
    return false;
  }
  ++counters_.rx;
  subscribers_.deliver(*f);
  return true;
}

void SlcanBus::reply(const char* text) {
  const std::size_t n = std::strlen(text);
  if (sizeof out_ - out_len_ < n) {
    ++counters_.errors;  // the peer is not reading; an answer it will never see
    return;
  }
  std::memcpy(out_ + out_len_, text, n);
  out_len_ += n;
}

void SlcanBus::flush_output() {
  std::size_t done = 0;
  while (done < out_len_) {
    auto w = port_.write(out_ + done, out_len_ - done);
    if (!w) {
      ++counters_.errors;
      out_len_ = 0;  // the port has failed: what was waiting cannot be delivered
      return;
    }
    if (*w == 0) break;
    done += *w;
  }
  std::memmove(out_, out_ + done, out_len_ - done);
  out_len_ -= done;
}

}  // namespace magpie::hal
