// MappedModel (lwit/mapped_model.h): mmap of a weight file, POSIX only.
#include "lwit/mapped_model.h"

#include <cerrno>
#include <cstring>

#if defined(__unix__) || defined(__APPLE__)
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#define LWIT_HAVE_MMAP 1
#endif

namespace lwit {

#if LWIT_HAVE_MMAP
namespace {

Status not_regular(const char* path, mode_t m) {
  const char* kind = S_ISDIR(m) ? "a directory" : S_ISFIFO(m) ? "a FIFO" : S_ISCHR(m) ? "a character device"
                     : S_ISBLK(m) ? "a block device" : S_ISSOCK(m) ? "a socket" : "unknown type";
  return Status::Error(StatusCode::kInvalidArgument, "%s: not a regular file (%s)", path, kind);
}

}  // namespace
#endif

MappedModel::~MappedModel() { close(); }

void MappedModel::unmap(const void* data, std::size_t size) {
#if LWIT_HAVE_MMAP
  if (data) munmap(const_cast<void*>(data), size);
#else
  (void)data;
  (void)size;
#endif
}

void MappedModel::close() {
  unmap(data_, size_);
  data_ = nullptr;
  size_ = 0;
}

Status MappedModel::open(const char* path) {
  close();
  if (!path || !*path) return Status::Error(StatusCode::kInvalidArgument, "model path is null or empty");
#if LWIT_HAVE_MMAP
  // Checked before the open, so that a device is never even opened, and after it (the path
  // may have changed); O_NONBLOCK: a FIFO put there in between must not block the open.
  struct stat st {};
  if (stat(path, &st) != 0) return Status::Error(StatusCode::kInvalidArgument, "%s: cannot open: %s", path, std::strerror(errno));
  if (!S_ISREG(st.st_mode)) return not_regular(path, st.st_mode);
  const int fd = ::open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) return Status::Error(StatusCode::kInvalidArgument, "%s: cannot open: %s", path, std::strerror(errno));
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return not_regular(path, st.st_mode);
  }
  if (st.st_size == 0) {
    ::close(fd);
    return Status::Error(StatusCode::kBadModel, "%s: file is empty", path);
  }
  void* p = mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE, fd, 0);
  const int err = errno;
  ::close(fd);  // the mapping stays valid without the descriptor
  if (p == MAP_FAILED) return Status::Error(StatusCode::kInvalidArgument, "%s: cannot map: %s", path, std::strerror(err));
  data_ = p;
  size_ = static_cast<std::size_t>(st.st_size);
  return Status::Ok();
#else
  return Status::Error(StatusCode::kInvalidArgument,
                       "%s: MappedModel needs mmap (POSIX): map or read the file into 64-byte aligned memory", path);
#endif
}

}  // namespace lwit
