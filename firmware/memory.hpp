// The firmware's memory map: the board's named arenas, carved once at init from one block,
// then frozen. `mem` prints used / high-water / capacity per arena.
#pragma once
#include <cstddef>
#include <memory>

#include "algo/core/arena.hpp"
#include "hal/board.hpp"

namespace magpie::fw {

constexpr int kMaxArenas = 8;

class MemoryMap {
 public:
  // Init stage: one allocation for all arenas of the board's budget.
  Status init(const hal::MemoryBudget& budget);
  void freeze() { frozen_ = true; }
  bool frozen() const { return frozen_; }

  Result<Arena*> arena(const char* name);
  int count() const { return count_; }
  const Arena& at(int i) const { return arenas_[i]; }
  std::size_t total_bytes() const { return total_; }

 private:
  std::unique_ptr<unsigned char[]> block_;
  Arena arenas_[kMaxArenas];
  int count_ = 0;
  std::size_t total_ = 0;
  bool frozen_ = false;
};

}  // namespace magpie::fw
