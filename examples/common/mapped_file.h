// A file mapped read-only into memory (the weight file is used in place from it): the
// runtime's lwit::MappedModel, with its one-line errors (naming the path) as a string.
// Page alignment of the mapping gives the 64-byte alignment the format relies on.
#pragma once

#include <cstddef>
#include <string>

#include "lwit/mapped_model.h"

namespace lwit_io {

class MappedFile {
 public:
  // Maps path read-only; on failure returns false with a one-line reason naming the path.
  bool open(const std::string& path, std::string* error);
  void close() { mapping_.close(); }

  const void* data() const { return mapping_.data(); }
  std::size_t size() const { return mapping_.size(); }

 private:
  lwit::MappedModel mapping_;
};

}  // namespace lwit_io
