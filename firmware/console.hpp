// One console per byte stream (stdio, a pty/serial port, the CAN gateway). All share one
// Dispatcher (the command table). Real-time bytes ('!' stop, '?' status, '~' resume) are taken
// out of the stream before the line parser, so they act even while a command is pending.
#pragma once
#include <cstddef>
#include <cstdint>

#include "firmware/command.hpp"
#include "hal/serial.hpp"

namespace magpie::fw {

constexpr int kMaxGroups = 6;
constexpr std::size_t kMaxLine = 256;

class Dispatcher {
 public:
  Status add_group(const CommandGroup& g);
  const Command* find(std::string_view verb, void** ctx) const;
  void help(Reply& out) const;
  int group_count() const { return n_; }
  const CommandGroup& group(int i) const { return groups_[i]; }

 private:
  CommandGroup groups_[kMaxGroups];
  int n_ = 0;
};

// What the console asks of its owner for real-time bytes.
struct RealtimeHandler {
  void (*on_byte)(void* ctx, char c, class Console& origin) = nullptr;
  void* ctx = nullptr;
};

struct ConsoleCounters {
  std::uint32_t lines = 0, ok = 0, errors = 0, realtime = 0, out_dropped = 0;
};

class Console {
 public:
  Console(hal::SerialPort& port, const Dispatcher& dispatcher, RealtimeHandler rt);
  // Bounded work: read what is waiting (up to one chunk), finish a pending command if it is
  // done, dispatch complete lines. Returns the number of final replies written.
  int poll();
  // An unsolicited line: written as "# <text>".
  void emit(const char* text);
  void write_raw(const char* s, std::size_t n);
  // Sent now and again whenever the port reports a new client.
  void banner(const char* text);
  bool pending() const { return pending_.poll != nullptr; }
  bool at_eof() const { return port_.at_eof() && queue_len_ == 0 && line_len_ == 0 && !pending(); }
  const ConsoleCounters& counters() const { return counters_; }

 private:
  void take_byte(char c);
  int end_of_line();
  int finish(const Status& s);
  void write_final(const Status& s);

  hal::SerialPort& port_;
  char banner_[96] = {};
  const Dispatcher& dispatcher_;
  RealtimeHandler rt_;
  char queue_[4096];
  std::size_t queue_head_ = 0, queue_len_ = 0;
  char line_[kMaxLine + 1];
  std::size_t line_len_ = 0;
  bool overflow_ = false;
  int bad_byte_ = -1;
  bool last_cr_ = false;
  char seq_[16] = {};
  Reply reply_;
  Pending pending_;
  ConsoleCounters counters_;
};

}  // namespace magpie::fw
