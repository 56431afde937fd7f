// The console's command vocabulary: tokenised arguments in, one reply out.
// A reply is zero or more data lines followed by exactly one final line:
//   [seq] ok <summary>      or      [seq] error:<code> <text>
#pragma once
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "algo/core/result.hpp"

namespace magpie::fw {

constexpr int kMaxArgs = 16;

struct Args {
  std::string_view verb;
  std::string_view v[kMaxArgs];
  int n = 0;
  std::string_view operator[](int i) const { return i < n ? v[i] : std::string_view(); }
  bool has(int i) const { return i < n; }
};

// Strict parsers: the whole token must be a finite number in range.
Result<double> parse_double(std::string_view tok, const char* what);
Result<long> parse_long(std::string_view tok, const char* what, long lo, long hi);
// Copies a token into a NUL-terminated buffer (for paths); bad_argument if it does not fit.
Status copy_token(std::string_view tok, char* out, std::size_t cap, const char* what);

class Reply {
 public:
  void line(const char* fmt, ...) __attribute__((format(printf, 2, 3)));   // a data line
  void summary(const char* fmt, ...) __attribute__((format(printf, 2, 3)));  // text after "ok "
  const char* data() const { return data_; }
  std::size_t data_len() const { return data_len_; }
  const char* summary_text() const { return summary_; }
  bool truncated() const { return truncated_; }
  void clear() {
    data_len_ = 0;
    data_[0] = summary_[0] = '\0';
    truncated_ = false;
  }

 private:
  char data_[8192] = {};
  std::size_t data_len_ = 0;
  char summary_[256] = {};
  bool truncated_ = false;
};

// A command that finishes later (e.g. `wait`): the console polls it each tick and holds the
// final reply (and further lines) until it reports done. Returning an error ends it too.
struct Pending {
  // Returns true when finished; fills reply/status.
  bool (*poll)(void* ctx, Reply& out, Status& status) = nullptr;
  void* ctx = nullptr;
};

using CommandFn = Status (*)(void* ctx, const Args& args, Reply& out, Pending& later);

struct Command {
  const char* verb;
  const char* usage;  // e.g. "arm J1..J6 | arm home"
  const char* help;   // one line, shown by `help`
  CommandFn fn;
};

// A table of commands and the context its handlers receive (the firmware, the board...).
struct CommandGroup {
  std::span<const Command> commands;
  void* ctx = nullptr;
};

}  // namespace magpie::fw
