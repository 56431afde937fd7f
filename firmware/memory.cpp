#include "firmware/memory.hpp"

#include <cstring>
#include <new>

namespace magpie::fw {

Status MemoryMap::init(const hal::MemoryBudget& budget) {
  if (frozen_) return Error::make(Err::internal, "memory map already frozen");
  if (budget.arena_count <= 0 || budget.arena_count > kMaxArenas)
    return Error::make(Err::config, "board declares %d arenas (1..%d allowed)", budget.arena_count, kMaxArenas);
  constexpr std::size_t kAlign = 64;
  std::size_t total = 0;
  for (int i = 0; i < budget.arena_count; ++i) total += (budget.arenas[i].bytes + kAlign - 1) / kAlign * kAlign;
  block_.reset(new (std::nothrow) unsigned char[total + kAlign]);
  if (!block_) return Error::make(Err::pool_exhausted, "cannot reserve %zu bytes for the arenas", total);
  // Touch every page now, at init: later first-touch page faults would land in task budgets.
  std::memset(block_.get(), 0, total + kAlign);
  auto base = reinterpret_cast<std::uintptr_t>(block_.get());
  std::size_t off = (kAlign - base % kAlign) % kAlign;
  for (int i = 0; i < budget.arena_count; ++i) {
    const std::size_t sz = (budget.arenas[i].bytes + kAlign - 1) / kAlign * kAlign;
    arenas_[i] = Arena(budget.arenas[i].name, block_.get() + off, budget.arenas[i].bytes);
    off += sz;
  }
  count_ = budget.arena_count;
  total_ = total;
  return {};
}

Result<Arena*> MemoryMap::arena(const char* name) {
  for (int i = 0; i < count_; ++i)
    if (std::strcmp(arenas_[i].name(), name) == 0) return &arenas_[i];
  return Error::make(Err::not_found, "no arena named '%s'", name);
}

}  // namespace magpie::fw
