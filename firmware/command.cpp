#include "firmware/command.hpp"

#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace magpie::fw {

Result<double> parse_double(std::string_view tok, const char* what) {
  char buf[64];
  if (tok.empty() || tok.size() >= sizeof buf) return Error::make(Err::bad_argument, "%s: expected a number", what);
  std::memcpy(buf, tok.data(), tok.size());
  buf[tok.size()] = '\0';
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(buf, &end);
  if (end != buf + tok.size() || errno == ERANGE || !std::isfinite(v))
    return Error::make(Err::bad_argument, "%s: '%s' is not a finite number", what, buf);
  return v;
}

Result<long> parse_long(std::string_view tok, const char* what, long lo, long hi) {
  char buf[32];
  if (tok.empty() || tok.size() >= sizeof buf) return Error::make(Err::bad_argument, "%s: expected an integer", what);
  std::memcpy(buf, tok.data(), tok.size());
  buf[tok.size()] = '\0';
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(buf, &end, 10);
  if (end != buf + tok.size() || errno == ERANGE)
    return Error::make(Err::bad_argument, "%s: '%s' is not an integer", what, buf);
  if (v < lo || v > hi) return Error::make(Err::out_of_range, "%s: %ld outside [%ld, %ld]", what, v, lo, hi);
  return v;
}

Status copy_token(std::string_view tok, char* out, std::size_t cap, const char* what) {
  if (tok.empty()) return Error::make(Err::bad_argument, "%s missing", what);
  if (tok.size() >= cap) return Error::make(Err::bad_argument, "%s longer than %zu bytes", what, cap - 1);
  std::memcpy(out, tok.data(), tok.size());
  out[tok.size()] = '\0';
  return {};
}

void Reply::line(const char* fmt, ...) {
  if (data_len_ + 2 >= sizeof data_) {
    truncated_ = true;
    return;
  }
  va_list ap;
  va_start(ap, fmt);
  const int n = std::vsnprintf(data_ + data_len_, sizeof data_ - data_len_ - 1, fmt, ap);
  va_end(ap);
  if (n < 0) return;
  std::size_t wrote = static_cast<std::size_t>(n);
  if (data_len_ + wrote >= sizeof data_ - 1) {
    wrote = sizeof data_ - 2 - data_len_;
    truncated_ = true;
  }
  data_len_ += wrote;
  data_[data_len_++] = '\n';
  data_[data_len_] = '\0';
}

void Reply::summary(const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(summary_, sizeof summary_, fmt, ap);
  va_end(ap);
}

}  // namespace magpie::fw
