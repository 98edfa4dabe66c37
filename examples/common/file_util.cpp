#include "file_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace lwit_io {
namespace {

const char* kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

std::string mib(std::size_t bytes) {
  return bytes % (std::size_t{1} << 20) == 0 ? std::to_string(bytes >> 20) + " MiB"
                                              : std::to_string(bytes) + " bytes";
}

bool check_regular(const std::string& path, const struct stat& st, const ReadLimit& limit,
                   std::string* error) {
  if (!S_ISREG(st.st_mode)) {
    *error = path + ": not a regular file (" + kind_of(st.st_mode) + ")";
    return false;
  }
  if (static_cast<uint64_t>(st.st_size) > limit.bytes) {
    *error = path + ": " + std::to_string(st.st_size) + " bytes, more than the " + mib(limit.bytes) +
             " allowed for " + limit.kind;
    return false;
  }
  return true;
}

bool write_all(int fd, const void* data, std::size_t bytes) {
  const char* p = static_cast<const char*>(data);
  while (bytes > 0) {
    const ssize_t n = ::write(fd, p, bytes);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = ENOSPC;
      return false;
    }
    p += n;
    bytes -= static_cast<std::size_t>(n);
  }
  return true;
}

// Refuses an output path that exists and is not a regular file (a symlink, a directory).
bool check_output_path(const std::string& path, std::string* error) {
  struct stat st;
  if (lstat(path.c_str(), &st) != 0) return true;  // does not exist yet
  if (S_ISLNK(st.st_mode)) {
    *error = path + ": is a symbolic link; refusing to write through it";
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    *error = path + ": exists and is " + kind_of(st.st_mode);
    return false;
  }
  return true;
}

std::string dir_of(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

}  // namespace

int open_regular_file(const std::string& path, const ReadLimit& limit, std::string* error) {
  struct stat st;
  if (stat(path.c_str(), &st) != 0) {
    *error = path + ": cannot open: " + std::strerror(errno);
    return -1;
  }
  // Checked before the open too, so that a device is never even opened.
  if (!check_regular(path, st, limit, error)) return -1;
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    *error = path + ": cannot open: " + std::strerror(errno);
    return -1;
  }
  if (fstat(fd, &st) != 0 || !check_regular(path, st, limit, error)) {
    if (error->empty()) *error = path + ": cannot stat: " + std::strerror(errno);
    ::close(fd);
    return -1;
  }
  return fd;
}

namespace {

// Reads a whole regular file into a vector<uint8_t> or a std::string.
template <typename Bytes>
bool read_whole(const std::string& path, Bytes* out, std::string* error, const ReadLimit& limit) {
  error->clear();
  const int fd = open_regular_file(path, limit, error);
  if (fd < 0) return false;
  struct stat st;
  out->clear();
  if (fstat(fd, &st) == 0) out->reserve(static_cast<std::size_t>(st.st_size));
  // The size may change after the check (or be 0, as in /proc): read to the end, and no
  // more than the limit.
  char chunk[1 << 16];
  while (true) {
    const ssize_t got = ::read(fd, chunk, sizeof(chunk));
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) {
      *error = path + ": read error: " + std::strerror(errno);
      ::close(fd);
      return false;
    }
    if (got == 0) break;
    if (out->size() + static_cast<std::size_t>(got) > limit.bytes) {
      *error = path + ": more than the " + mib(limit.bytes) + " allowed for " + limit.kind;
      ::close(fd);
      return false;
    }
    out->insert(out->end(), chunk, chunk + got);
  }
  ::close(fd);
  return true;
}

}  // namespace

bool read_file(const std::string& path, std::vector<uint8_t>* out, std::string* error,
               const ReadLimit& limit) {
  return read_whole(path, out, error, limit);
}

bool read_text_file(const std::string& path, std::string* out, std::string* error,
                    const ReadLimit& limit) {
  return read_whole(path, out, error, limit);
}

OutputFile::~OutputFile() { abandon(); }

bool OutputFile::open(const std::string& path, std::string* error) {
  abandon();
  if (!check_output_path(path, error)) return false;
  const std::size_t slash = path.find_last_of('/');
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  std::string temp = dir_of(path) + "/." + base + ".tmp.XXXXXX";
  const int fd = mkostemp(&temp[0], O_CLOEXEC);  // O_EXCL: never follows a planted link
  if (fd < 0) {
    *error = path + ": cannot create: " + std::strerror(errno);
    return false;
  }
  fchmod(fd, 0644);
  fd_ = fd;
  path_ = path;
  temp_ = temp;
  return true;
}

bool OutputFile::write(const void* data, std::size_t bytes, std::string* error) {
  if (fd_ < 0) {
    *error = path_ + ": not open for writing";
    return false;
  }
  if (!write_all(fd_, data, bytes)) {
    *error = path_ + ": write error: " + std::strerror(errno);
    return false;
  }
  return true;
}

bool OutputFile::commit_as(const std::string& path, std::string* error) {
  if (fd_ < 0) {
    *error = path_ + ": not open for writing";
    return false;
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    *error = path_ + ": write error at close: " + std::strerror(errno);
    ::unlink(temp_.c_str());
    return false;
  }
  // Checked again: a symlink planted at the path while writing is refused too (rename
  // would replace the link itself, never write through it).
  if (!check_output_path(path, error)) {
    ::unlink(temp_.c_str());
    return false;
  }
  if (std::rename(temp_.c_str(), path.c_str()) != 0) {
    *error = path + ": cannot rename into place: " + std::strerror(errno);
    ::unlink(temp_.c_str());
    return false;
  }
  temp_.clear();
  return true;
}

void OutputFile::abandon() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!temp_.empty()) ::unlink(temp_.c_str());
  temp_.clear();
}

bool remove_file(const std::string& path, std::string* error) {
  struct stat st;
  if (lstat(path.c_str(), &st) != 0) return true;
  if (!S_ISREG(st.st_mode) && !S_ISLNK(st.st_mode)) {
    *error = path + ": exists and is " + kind_of(st.st_mode);
    return false;
  }
  if (::unlink(path.c_str()) != 0) {
    *error = path + ": cannot remove: " + std::strerror(errno);
    return false;
  }
  return true;
}

bool write_file(const std::string& path, const void* data, std::size_t bytes, std::string* error) {
  OutputFile f;
  error->clear();
  return f.open(path, error) && f.write(data, bytes, error) && f.commit(error);
}

std::string join_path(const std::string& dir, const std::string& name) {
  if (dir.empty() || (!name.empty() && name[0] == '/')) return name;
  if (dir.back() == '/') return dir + name;
  return dir + "/" + name;
}

bool make_dirs(const std::string& dir, std::string* error) {
  if (dir.empty()) return true;
  struct stat st;
  if (stat(dir.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) return true;
    *error = dir + ": exists and is not a directory";
    return false;
  }
  const std::size_t slash = dir.find_last_of('/', dir.size() > 1 ? dir.size() - 2 : 0);
  if (slash != std::string::npos && slash > 0 && !make_dirs(dir.substr(0, slash), error)) return false;
  if (mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
    *error = dir + ": cannot create directory: " + std::strerror(errno);
    return false;
  }
  return true;
}

}  // namespace lwit_io
