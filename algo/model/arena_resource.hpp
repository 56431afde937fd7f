// std::pmr adapter over a named bump Arena, so the modeling job's containers draw from the
// board's modeling arena and its high-water mark is measured, not guessed.
// A bump arena never frees: deallocate is a no-op and the job resets the arena when it starts.
// Exhaustion cannot be a return value inside std::pmr (allocate must return memory), so it
// throws std::bad_alloc; the job catches it at its step() boundary and reports
// Err::pool_exhausted with the arena's name (see model_job.cpp).
#pragma once
#include <memory_resource>
#include <new>

#include "algo/core/arena.hpp"

namespace magpie::model {

class ArenaResource final : public std::pmr::memory_resource {
 public:
  explicit ArenaResource(Arena& arena) : arena_(&arena) {}
  Arena& arena() const { return *arena_; }
  const char* last_failure() const { return failure_.text; }

 private:
  void* do_allocate(std::size_t bytes, std::size_t align) override {
    auto r = arena_->allocate(bytes, align);
    if (!r) {
      failure_ = r.error();
      throw std::bad_alloc();
    }
    return *r;
  }
  void do_deallocate(void*, std::size_t, std::size_t) override {}
  bool do_is_equal(const std::pmr::memory_resource& o) const noexcept override { return this == &o; }

  Arena* arena_;
  Error failure_;
};

}  // namespace magpie::model
