#include "hal/drivers/posix_storage.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace magpie::hal {

Result<std::string> PosixStorage::path_of(const char* name) const {
  if (name == nullptr || name[0] == '\0' || name[0] == '/' || std::strstr(name, ".."))
    return Error::make(Err::bad_argument, "bad storage name '%s'", name ? name : "");
  return root_ + "/" + name;
}

Status PosixStorage::write_atomic(const char* name, const void* data, std::size_t size) {
  auto p = path_of(name);
  if (!p) return p.error();
  ::mkdir(root_.c_str(), 0755);
  const std::string tmp = *p + ".partial";
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return Error::make(Err::io, "open '%s': %s", name, std::strerror(errno));
  std::size_t todo = size;
  if (cutoff_ >= 0 && static_cast<std::size_t>(cutoff_) < size) todo = static_cast<std::size_t>(cutoff_);
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::size_t done = 0;
  while (done < todo) {
    ssize_t n = ::write(fd, bytes + done, todo - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      ::unlink(tmp.c_str());
      return Error::make(Err::io, "write '%s': %s", name, std::strerror(errno));
    }
    done += static_cast<std::size_t>(n);
  }
  if (todo < size) {  // injected cut: the temp file stays partial, the old file untouched
    ::close(fd);
    return Error::make(Err::io, "write '%s' cut off after %zu of %zu bytes", name, todo, size);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmp.c_str());
    return Error::make(Err::io, "sync '%s': %s", name, std::strerror(errno));
  }
  if (::rename(tmp.c_str(), p->c_str()) != 0) return Error::make(Err::io, "rename '%s': %s", name, std::strerror(errno));
  return {};
}

Result<std::string> PosixStorage::read(const char* name) const {
  auto p = path_of(name);
  if (!p) return p.error();
  int fd = ::open(p->c_str(), O_RDONLY);
  if (fd < 0) return Error::make(Err::not_found, "no stored file '%s'", name);
  std::string out;
  char buf[65536];
  for (;;) {
    ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      return Error::make(Err::io, "read '%s': %s", name, std::strerror(errno));
    }
    if (n == 0) break;
    out.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return out;
}

bool PosixStorage::exists(const char* name) const {
  auto p = path_of(name);
  struct stat st;
  return p && ::stat(p->c_str(), &st) == 0;
}

Status PosixStorage::remove(const char* name) {
  auto p = path_of(name);
  if (!p) return p.error();
  if (::unlink(p->c_str()) != 0) return Error::make(Err::not_found, "no stored file '%s'", name);
  return {};
}

}  // namespace magpie::hal
