#include "firmware/console.hpp"

#include <cstdio>
#include <cstring>

namespace magpie::fw {

// ---- dispatcher ----------------------------------------------------------------------------
Status Dispatcher::add_group(const CommandGroup& g) {
  if (n_ >= kMaxGroups) return Error::make(Err::pool_exhausted, "console: more than %d command groups", kMaxGroups);
  for (const Command& c : g.commands) {
    void* ignored = nullptr;
    if (find(c.verb, &ignored) != nullptr) return Error::make(Err::config, "console: verb '%s' registered twice", c.verb);
  }
  groups_[n_++] = g;
  return {};
}

const Command* Dispatcher::find(std::string_view verb, void** ctx) const {
  for (int i = 0; i < n_; ++i)
    for (const Command& c : groups_[i].commands)
      if (verb == c.verb) {
        *ctx = groups_[i].ctx;
        return &c;
      }
  return nullptr;
}

void Dispatcher::help(Reply& out) const {
  int count = 0;
  for (int i = 0; i < n_; ++i)
    for (const Command& c : groups_[i].commands) {
      out.line("%-40s %s", c.usage, c.help);
      ++count;
    }
  out.line("%-40s %s", "! ? ~ (real-time bytes)", "emergency stop / one status line / resume");
  out.summary("help %d", count);
}

// ---- console -------------------------------------------------------------------------------
namespace {
bool is_realtime(char c) { return c == '!' || c == '?' || c == '~'; }
bool is_space(char c) { return c == ' ' || c == '\t'; }
}  // namespace

Console::Console(hal::SerialPort& port, const Dispatcher& dispatcher, RealtimeHandler rt)
    : port_(port), dispatcher_(dispatcher), rt_(rt) {}

void Console::write_raw(const char* s, std::size_t n) {
  while (n > 0) {
    auto w = port_.write(s, n);
    if (!w || *w == 0) {
      ++counters_.out_dropped;
      return;
    }
    s += *w;
    n -= *w;
  }
}

void Console::emit(const char* text) {
  char buf[320];
  const int n = std::snprintf(buf, sizeof buf, "# %s\n", text);
  if (n > 0) write_raw(buf, static_cast<std::size_t>(n) < sizeof buf ? static_cast<std::size_t>(n) : sizeof buf - 1);
}

void Console::banner(const char* text) {
  std::snprintf(banner_, sizeof banner_, "%s", text);
  (void)port_.take_connect_event();  // a client already there gets this first banner
  emit(banner_);
}

int Console::poll() {
  if (port_.take_connect_event()) emit(banner_);
  // 1. Pull bytes in; real-time bytes act at once, the rest queue for the line parser.
  char chunk[512];
  const std::size_t room = sizeof queue_ - queue_len_;
  if (room >= sizeof chunk) {
    auto r = port_.read(chunk, sizeof chunk);
    if (r && *r > 0) {
      for (std::size_t i = 0; i < *r; ++i) {
        const char c = chunk[i];
        if (is_realtime(c)) {
          ++counters_.realtime;
          if (rt_.on_byte) rt_.on_byte(rt_.ctx, c, *this);
          continue;
        }
        queue_[(queue_head_ + queue_len_) % sizeof queue_] = c;
        ++queue_len_;
      }
    }
  }
  int replies = 0;
  // 2. A pending command holds everything behind it until it is done.
  if (pending_.poll != nullptr) {
    Status st;
    if (!pending_.poll(pending_.ctx, reply_, st)) return 0;
    pending_ = Pending{};
    replies += finish(st);
  }
  // 3. Dispatch complete lines.
  while (queue_len_ > 0 && pending_.poll == nullptr) {
    const char c = queue_[queue_head_];
    queue_head_ = (queue_head_ + 1) % sizeof queue_;
    --queue_len_;
    if (c == '\n' && last_cr_) {  // CRLF is one line end
      last_cr_ = false;
      continue;
    }
    last_cr_ = (c == '\r');
    if (c == '\n' || c == '\r') {
      replies += end_of_line();
      continue;
    }
    take_byte(c);
  }
  return replies;
}

void Console::take_byte(char c) {
  const auto u = static_cast<unsigned char>(c);
  if ((u < 0x20 && c != '\t') || u >= 0x7f) {
    if (bad_byte_ < 0) bad_byte_ = u;
    return;
  }
  if (line_len_ >= kMaxLine) {
    overflow_ = true;
    return;
  }
  line_[line_len_++] = c;
}

int Console::end_of_line() {
  ++counters_.lines;
  line_[line_len_] = '\0';
  reply_.clear();
  seq_[0] = '\0';
  const bool overflow = overflow_;
  const int bad = bad_byte_;
  overflow_ = false;
  bad_byte_ = -1;
  const std::size_t len = line_len_;
  line_len_ = 0;

  std::size_t i = 0;
  while (i < len && is_space(line_[i])) ++i;
  // Optional "[seq]" tag, echoed on the final line when it is well formed.
  if (i < len && line_[i] == '[') {
    std::size_t k = i + 1;
    while (k < len && k - i <= 10 && line_[k] >= '0' && line_[k] <= '9') ++k;
    if (k < len && line_[k] == ']' && k > i + 1) {
      std::memcpy(seq_, line_ + i, k - i + 1);
      seq_[k - i + 1] = '\0';
      i = k + 1;
    } else {
      return finish(Error::make(Err::syntax, "bad [seq] tag: expected [digits]"));
    }
  }
  if (overflow) return finish(Error::make(Err::line_too_long, "line longer than %zu bytes ignored", kMaxLine));
  if (bad >= 0) return finish(Error::make(Err::syntax, "non-printable byte 0x%02x in line", bad));

  Args args;
  while (i < len) {
    while (i < len && is_space(line_[i])) ++i;
    if (i >= len) break;
    std::size_t k = i;
    while (k < len && !is_space(line_[k])) ++k;
    const std::string_view tok(line_ + i, k - i);
    if (args.verb.empty()) {
      args.verb = tok;
    } else {
      if (args.n >= kMaxArgs) return finish(Error::make(Err::syntax, "more than %d arguments", kMaxArgs));
      args.v[args.n++] = tok;
    }
    i = k;
  }
  if (args.verb.empty()) return finish(Status());  // a blank line is answered "ok"
  void* ctx = nullptr;
  const Command* cmd = dispatcher_.find(args.verb, &ctx);
  if (cmd == nullptr) {
    char verb[40];
    const std::size_t n = args.verb.size() < sizeof verb - 1 ? args.verb.size() : sizeof verb - 1;
    std::memcpy(verb, args.verb.data(), n);
    verb[n] = '\0';
    return finish(Error::make(Err::unknown_command, "unknown command '%s' (try help)", verb));
  }
  Pending later;
  const Status st = cmd->fn(ctx, args, reply_, later);
  if (st.ok() && later.poll != nullptr) {
    pending_ = later;
    return 0;
  }
  return finish(st);
}

int Console::finish(const Status& s) {
  if (s.ok()) {
    write_raw(reply_.data(), reply_.data_len());
    ++counters_.ok;
  } else {
    ++counters_.errors;
  }
  write_final(s);
  return 1;
}

void Console::write_final(const Status& s) {
  char buf[400];
  const char* sep = seq_[0] ? " " : "";
  int n;
  if (s.ok()) {
    const char* text = reply_.summary_text();
    n = std::snprintf(buf, sizeof buf, "%s%sok%s%s\n", seq_, sep, text[0] ? " " : "", text);
  } else {
    n = std::snprintf(buf, sizeof buf, "%s%serror:%d %s\n", seq_, sep, static_cast<int>(s.code()), s.message());
  }
  if (n > 0) write_raw(buf, static_cast<std::size_t>(n) < sizeof buf ? static_cast<std::size_t>(n) : sizeof buf - 1);
}

}  // namespace magpie::fw
