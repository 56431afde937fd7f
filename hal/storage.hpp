#pragma once
#include <cstddef>
#include <string>

#include "algo/core/result.hpp"

namespace magpie::hal {

// Files under one root. write_atomic() never leaves a half-written file under `name`:
// a cut-off write leaves the previous content intact.
class Storage {
 public:
  virtual ~Storage() = default;
  virtual Status write_atomic(const char* name, const void* data, std::size_t size) = 0;
  virtual Result<std::string> read(const char* name) const = 0;
  virtual bool exists(const char* name) const = 0;
  virtual Status remove(const char* name) = 0;
};

}  // namespace magpie::hal
