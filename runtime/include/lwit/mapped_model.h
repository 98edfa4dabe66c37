// A weight file mapped read-only into memory, ready for Agent::init (lwit/agent.h):
//
//   lwit::MappedModel model;
//   lwit::Status s = model.open("model.lwt");        // "model.lwt: cannot open: No such file ..."
//   if (s.ok()) s = agent.init(model.data(), model.size(), workspace, sizeof(workspace));
//
// The mapping is page-aligned, which satisfies the weight file's 64-byte alignment rule
// (weights/FORMAT.md): memory the caller fills itself (a read() buffer, flash) must start
// at a multiple of lwit::kAlignment, which model_buffer_aligned() tells, or ModelFile::open
// and Agent::init refuse it. The mapping stays valid until close() or destruction; keep
// the MappedModel alive while an Agent uses it. No heap allocation (mmap is not the heap);
// POSIX only: elsewhere open() returns an error and the caller maps the file its own way.
#pragma once

#include <cstddef>
#include <cstdint>

#include "lwit/sizes.h"
#include "lwit/export.h"
#include "lwit/status.h"

namespace lwit {

// The weight-file rule for a model buffer: its first byte at a multiple of kAlignment.
inline bool model_buffer_aligned(const void* data) {
  return reinterpret_cast<std::uintptr_t>(data) % kAlignment == 0;
}

class LWIT_API MappedModel {
 public:
  MappedModel() = default;
  ~MappedModel();
  MappedModel(const MappedModel&) = delete;
  MappedModel& operator=(const MappedModel&) = delete;

  // Maps `path` read-only (any previous mapping is closed first). Errors, naming the path:
  // kInvalidArgument for a null or empty path or a file that cannot be opened, is not a
  // regular file (checked before the open too, so that a device is never opened) or cannot
  // be mapped (with the system's reason); kBadModel for an empty file. The contents are checked by ModelFile::open / Agent::init.
  Status open(const char* path);
  void close();

  // Gives up the mapping without unmapping it (for the C API's lwit_model_map): the caller
  // unmaps it later with unmap(data, size).
  void release() {
    data_ = nullptr;
    size_ = 0;
  }
  static void unmap(const void* data, std::size_t size);

  bool is_open() const { return data_ != nullptr; }
  const void* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  void* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace lwit
