#pragma once
#include <string>

#include "hal/storage.hpp"

namespace magpie::hal {

// Files under a root directory; atomic replace by write-to-temp, fsync, rename.
class PosixStorage : public Storage {
 public:
  explicit PosixStorage(std::string root) : root_(std::move(root)) {}
  Status write_atomic(const char* name, const void* data, std::size_t size) override;
  Result<std::string> read(const char* name) const override;
  bool exists(const char* name) const override;
  Status remove(const char* name) override;
  const std::string& root() const { return root_; }
  // Test hook for the emulator's "storage write cut off" fault: stop after this many bytes
  // of the temp file and report an I/O error, as a power cut would.
  void set_cutoff(long bytes) { cutoff_ = bytes; }

 private:
  Result<std::string> path_of(const char* name) const;
  std::string root_;
  long cutoff_ = -1;
};

}  // namespace magpie::hal
