#include "mapped_file.h"

namespace lwit_io {

bool MappedFile::open(const std::string& path, std::string* error) {
  const lwit::Status s = mapping_.open(path.c_str());
  if (!s.ok()) *error = s.message;
  return s.ok();
}

}  // namespace lwit_io
