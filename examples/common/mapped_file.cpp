#include "mapped_file.h"

#include "file_util.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace lwit_io {

MappedFile::~MappedFile() { close(); }

void MappedFile::close() {
  if (data_) munmap(data_, size_);
  data_ = nullptr;
  size_ = 0;
}

bool MappedFile::open(const std::string& path, std::string* error) {
  close();
  // A regular file only, opened so that a FIFO or a device can never block (file_util.h).
  const int fd = open_regular_file(path, kMappedFileLimit, error);
  if (fd < 0) return false;
  struct stat st;
  if (fstat(fd, &st) != 0) {
    *error = path + ": cannot stat: " + std::strerror(errno);
    ::close(fd);
    return false;
  }
  if (st.st_size == 0) {
    *error = path + ": file is empty";
    ::close(fd);
    return false;
  }
  void* p = mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE, fd, 0);
  const int err = errno;
  ::close(fd);  // the mapping stays valid without the descriptor
  if (p == MAP_FAILED) {
    *error = path + ": cannot map: " + std::strerror(err);
    return false;
  }
  data_ = p;
  size_ = static_cast<std::size_t>(st.st_size);
  return true;
}

}  // namespace lwit_io
