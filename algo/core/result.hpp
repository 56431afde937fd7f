// Errors are values: every fallible call returns Status or Result<T>.
// The message lives in a fixed buffer so that building an error on a control-rate path never
// touches the heap.
#pragma once
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <new>
#include <type_traits>
#include <utility>

namespace magpie {

// Numeric codes are part of the console protocol (README "Error codes"): never renumber.
enum class Err : int {
  ok = 0,
  syntax = 1,            // malformed line / token
  unknown_command = 2,   // verb not in the table
  bad_argument = 3,      // argument missing, not a number, wrong kind
  out_of_range = 4,      // value outside limits
  busy = 5,              // a job is already running / resource in use
  estopped = 6,          // motion refused while emergency-stopped
  pool_exhausted = 7,    // a fixed pool or arena is full (message names it)
  io = 8,                // file or device I/O failed
  corrupt_data = 9,      // a file or frame failed validation
  not_found = 10,        // file, object or entry missing
  hardware = 11,         // a device faulted or went silent
  timeout = 12,          // deadline passed
  no_texture = 13,       // modeling: too few trackable features
  too_few_views = 14,    // modeling: not enough registered views
  infeasible = 15,       // planning: nothing satisfies the constraints
  line_too_long = 16,    // console line over the buffer
  config = 17,           // board description or task table invalid
  internal = 18,         // a bug: an invariant did not hold
};

const char* err_name(Err e);

struct Error {
  Err code = Err::ok;
  char text[120] = {};

  static Error make(Err c, const char* fmt, ...) __attribute__((format(printf, 2, 3))) {
    va_list ap;
    va_start(ap, fmt);
    Error e = vmake(c, fmt, ap);
    va_end(ap);
    return e;
  }
  // For functions that take their own printf-style arguments and pass them on.
  static Error vmake(Err c, const char* fmt, va_list ap) __attribute__((format(printf, 2, 0))) {
    Error e;
    e.code = c;
    std::vsnprintf(e.text, sizeof e.text, fmt, ap);
    return e;
  }
};

// Status: success or an Error.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(const Error& e) : err_(e) {}  // NOLINT: implicit on purpose (return Error::make(...))
  bool ok() const { return err_.code == Err::ok; }
  explicit operator bool() const { return ok(); }
  const Error& error() const { return err_; }
  Err code() const { return err_.code; }
  const char* message() const { return err_.text; }

 private:
  Error err_;
};

inline Status ok_status() { return Status(); }

// Result<T>: a T or an Error. No exceptions, no heap.
template <class T>
class [[nodiscard]] Result {
 public:
  Result(const T& v) : has_(true) { new (&storage_) T(v); }           // NOLINT
  Result(T&& v) : has_(true) { new (&storage_) T(std::move(v)); }     // NOLINT
  Result(const Error& e) : has_(false), err_(e) {}                    // NOLINT
  Result(const Status& s) : has_(false), err_(s.error()) {}           // NOLINT: must carry an error
  Result(const Result& o) : has_(o.has_), err_(o.err_) {
    if (has_) new (&storage_) T(*o.ptr());
  }
  Result(Result&& o) noexcept : has_(o.has_), err_(o.err_) {
    if (has_) new (&storage_) T(std::move(*o.ptr()));
  }
  Result& operator=(Result o) {
    this->~Result();
    new (this) Result(std::move(o));
    return *this;
  }
  ~Result() {
    if (has_) ptr()->~T();
  }
  bool ok() const { return has_; }
  explicit operator bool() const { return has_; }
  T& value() { return *ptr(); }
  const T& value() const { return *ptr(); }
  T* operator->() { return ptr(); }
  const T* operator->() const { return ptr(); }
  T& operator*() { return *ptr(); }
  const T& operator*() const { return *ptr(); }
  const Error& error() const { return err_; }
  Status status() const { return has_ ? Status() : Status(err_); }

 private:
  T* ptr() { return std::launder(reinterpret_cast<T*>(&storage_)); }
  const T* ptr() const { return std::launder(reinterpret_cast<const T*>(&storage_)); }
  alignas(T) unsigned char storage_[sizeof(T)];
  bool has_;
  Error err_;
};

}  // namespace magpie

// Propagate an error from a Status-returning expression.
#define MAGPIE_TRY(expr)                         \
  do {                                           \
    ::magpie::Status magpie_s_ = (expr);         \
    if (!magpie_s_.ok()) return magpie_s_.error(); \
  } while (0)
