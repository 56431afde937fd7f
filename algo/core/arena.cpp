#include "algo/core/arena.hpp"

namespace magpie {

Result<void*> Arena::allocate(std::size_t bytes, std::size_t align) {
  if (align == 0 || (align & (align - 1)) != 0)
    return Error::make(Err::internal, "arena '%s': bad alignment %zu", name_, align);
  std::uintptr_t start = reinterpret_cast<std::uintptr_t>(base_) + used_;
  std::size_t pad = (align - (start % align)) % align;
  if (base_ == nullptr || pad + bytes > cap_ - used_)
    return Error::make(Err::pool_exhausted, "arena '%s' exhausted: need %zu B, %zu of %zu B used",
                       name_, bytes, used_, cap_);
  used_ += pad;
  void* p = base_ + used_;
  used_ += bytes;
  if (used_ > high_water_) high_water_ = used_;
  return p;
}

}  // namespace magpie
