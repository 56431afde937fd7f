// Scratch memory for one phase (a bundle adjustment, one dense pair): everything allocated from
// the modeling arena inside the scope is given back when it ends. Containers that outlive the
// scope must not grow inside it (they are sized before it opens).
#pragma once
#include <memory_resource>

#include "algo/model/arena_resource.hpp"

namespace magpie::model {

class ScratchScope {
 public:
  explicit ScratchScope(std::pmr::memory_resource* mr) {
    if (auto* a = dynamic_cast<ArenaResource*>(mr)) {
      arena_ = &a->arena();
      mark_ = arena_->mark();
    }
  }
  ~ScratchScope() {
    if (arena_) arena_->rewind(mark_);
  }
  ScratchScope(const ScratchScope&) = delete;
  ScratchScope& operator=(const ScratchScope&) = delete;

 private:
  Arena* arena_ = nullptr;
  std::size_t mark_ = 0;
};

}  // namespace magpie::model
