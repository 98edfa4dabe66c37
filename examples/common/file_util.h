// Bounded, non-blocking reads of regular files; checked, atomic writes; path helpers for
// lwit_io. Errors are one line that names the path and the reason.
//
// Reads: only regular files (through symlinks) are read, opened with O_NONBLOCK after a
// stat, so that a FIFO, a device or a directory is refused and can never block; a file
// larger than its kind's limit is refused before it is read.
// Writes: to a temporary name in the same directory, every write and the close checked,
// then renamed into place; an existing symlink (or non-regular file) at the output path is
// refused, never followed or replaced.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace lwit_io {

// The most a read of one kind of input may take. The episode limits hold every valid input
// with room to spare (a frame image is 300x300, a .npy at most 32 x 300 x 300 float32 masks).
struct ReadLimit {
  std::size_t bytes;
  const char* kind;  // names the limit in messages: "episode.json", "an image", ...
};
constexpr ReadLimit kEpisodeJsonLimit = {std::size_t{64} << 20, "episode.json"};
constexpr ReadLimit kImageLimit = {std::size_t{8} << 20, "an image"};
constexpr ReadLimit kNpyLimit = {std::size_t{16} << 20, "a .npy file"};
// Other reads (test fixtures, tools).
constexpr ReadLimit kAnyFileLimit = {std::size_t{1} << 30, "a file"};

// Opens path read-only, non-blocking, close-on-exec, after checking (before and after the
// open) that it is a regular file within limit. Returns the descriptor, or -1 with *error.
int open_regular_file(const std::string& path, const ReadLimit& limit, std::string* error);

// Reads a whole regular file of at most limit.bytes.
bool read_file(const std::string& path, std::vector<uint8_t>* out, std::string* error,
               const ReadLimit& limit = kAnyFileLimit);
bool read_text_file(const std::string& path, std::string* out, std::string* error,
                    const ReadLimit& limit = kAnyFileLimit);

// Writes data as path (temporary file + rename; see above).
bool write_file(const std::string& path, const void* data, std::size_t bytes, std::string* error);

// A file written line by line under a temporary name and renamed into place by commit().
// Each line is one write() of the whole line, so the file only ever holds whole lines.
class OutputFile {
 public:
  OutputFile() = default;
  ~OutputFile();  // abandons an uncommitted file
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  bool open(const std::string& path, std::string* error);
  // Writes bytes (one line, newline included, for a line file); false on any failure.
  bool write(const void* data, std::size_t bytes, std::string* error);
  // Closes (checked) and renames the temporary file to the path (commit_as: to another
  // path in the same directory).
  bool commit(std::string* error) { return commit_as(path_, error); }
  bool commit_as(const std::string& path, std::string* error);
  // Removes the temporary file.
  void abandon();
  bool is_open() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  std::string path_, temp_;
};

// Removes path when it is a regular file or a symbolic link (never what a link points to);
// true when nothing is left there.
bool remove_file(const std::string& path, std::string* error);

// "dir" + "/" + "name" (name returned as is when absolute or dir is empty).
std::string join_path(const std::string& dir, const std::string& name);

// Creates dir (and missing parents); true when it exists afterwards.
bool make_dirs(const std::string& dir, std::string* error);

}  // namespace lwit_io
