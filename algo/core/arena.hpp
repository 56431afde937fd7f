// Fixed memory: a named bump arena over a buffer handed in at init, and a typed fixed pool.
// Exhausting either is an error value naming it (Err::pool_exhausted), never a crash.
// Algorithms take an Arena& for all working memory; a job resets its arena when it starts.
#pragma once
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <new>
#include <span>
#include <type_traits>

#include "algo/core/result.hpp"

namespace magpie {

struct MemStats {
  const char* name;
  std::size_t used;
  std::size_t high_water;
  std::size_t capacity;
};

class Arena {
 public:
  Arena() = default;
  Arena(const char* name, void* buffer, std::size_t capacity)
      : name_(name), base_(static_cast<std::uint8_t*>(buffer)), cap_(capacity) {}

  Result<void*> allocate(std::size_t bytes, std::size_t align = alignof(std::max_align_t));

  template <class T>
  Result<std::span<T>> alloc_array(std::size_t n) {
    static_assert(std::is_trivially_destructible_v<T>, "arena memory is never destructed");
    auto r = allocate(n * sizeof(T), alignof(T));
    if (!r) return r.error();
    T* p = static_cast<T*>(*r);
    if constexpr (std::is_trivially_default_constructible_v<T>) {
      std::memset(static_cast<void*>(p), 0, n * sizeof(T));
    } else {
      for (std::size_t i = 0; i < n; ++i) new (p + i) T();
    }
    return std::span<T>(p, n);
  }

  // Rewind to a mark taken earlier (scratch memory for one phase of a job).
  std::size_t mark() const { return used_; }
  void rewind(std::size_t mark) { used_ = mark <= used_ ? mark : used_; }
  void reset() {
    used_ = 0;
    ++resets_;
  }
  // Whether memory handed out earlier is still allocated: [p, p + bytes) lies below the top and
  // the arena was not reset since `resets` (a count taken when it was handed out) was read.
  std::uint32_t resets() const { return resets_; }
  bool live(const void* p, std::size_t bytes, std::uint32_t resets) const {
    const auto* q = static_cast<const std::uint8_t*>(p);
    return resets == resets_ && q >= base_ && q + bytes <= base_ + used_;
  }

  MemStats stats() const { return {name_, used_, high_water_, cap_}; }
  const char* name() const { return name_; }
  std::size_t capacity() const { return cap_; }
  std::size_t used() const { return used_; }
  std::size_t high_water() const { return high_water_; }

 private:
  const char* name_ = "unnamed";
  std::uint8_t* base_ = nullptr;
  std::size_t cap_ = 0;
  std::size_t used_ = 0;
  std::uint32_t resets_ = 0;
  std::size_t high_water_ = 0;
};

// Fixed-capacity pool of T slots with a free list; storage is inline (no heap).
template <class T, std::size_t N>
class Pool {
 public:
  explicit Pool(const char* name) : name_(name) {
    for (std::size_t i = 0; i < N; ++i) next_[i] = i + 1;
  }
  Result<T*> acquire() {
    if (head_ >= N) return Error::make(Err::pool_exhausted, "pool '%s' exhausted (%zu slots)", name_, N);
    std::size_t i = head_;
    head_ = next_[i];
    ++used_;
    if (used_ > high_water_) high_water_ = used_;
    return new (slot(i)) T();
  }
  void release(T* p) {
    std::size_t i = static_cast<std::size_t>(reinterpret_cast<unsigned char*>(p) - storage_) / sizeof(T);
    if (i >= N) return;
    p->~T();
    next_[i] = head_;
    head_ = i;
    --used_;
  }
  MemStats stats() const { return {name_, used_ * sizeof(T), high_water_ * sizeof(T), N * sizeof(T)}; }

 private:
  T* slot(std::size_t i) { return reinterpret_cast<T*>(storage_ + i * sizeof(T)); }
  const char* name_;
  alignas(T) unsigned char storage_[N * sizeof(T)];
  std::size_t next_[N];
  std::size_t head_ = 0;
  std::size_t used_ = 0;
  std::size_t high_water_ = 0;
};

}  // namespace magpie
