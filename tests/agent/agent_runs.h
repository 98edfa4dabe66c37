// Helpers of the agent tests: load an episode (BYO detections or example frames), run it
// through an Agent, and turn every defined output into bytes, so that runs can be
// compared bit for bit. Header-only; the caller REQUIREs the returned Status.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "agent_result_bytes.h"
#include "episode.h"
#include "lwit/agent.h"

namespace agent_runs {

struct LoadedEpisode {
  lwit_io::Episode episode;
  std::vector<lwit_io::FrameData> frames;
  std::vector<const char*> instructions;
};

// The first `count` frames (all for count < 0) of the episode in `dir`.
inline void load_episode(const std::string& dir, int count, LoadedEpisode* e) {
  std::string error;
  REQUIRE_MESSAGE(lwit_io::read_episode(dir, &e->episode, &error), error);
  const int all = static_cast<int>(e->episode.frames.size());
  e->frames.resize(static_cast<std::size_t>(count < 0 || count > all ? all : count));
  for (std::size_t i = 0; i < e->frames.size(); ++i) {
    REQUIRE_MESSAGE(lwit_io::load_frame(e->episode, static_cast<int>(i), &e->frames[i], &error), error);
  }
  for (const std::string& s : e->episode.instructions) e->instructions.push_back(s.c_str());
}

// Results as bytes: tests/support/agent_result_bytes.h.
using lwit_test::append_policy_result;
using lwit_test::append_result;

// A whole episode (begin_episode, then a step per frame until done) as bytes: from the
// frames' detections (step_detections, with the center masks when the frame has them) or
// from their images (step). Thread-safe for distinct agents: no doctest macro inside.
inline lwit::Status run_episode(lwit::Agent& agent, const LoadedEpisode& e, bool from_images,
                                lwit::Executor& ex, std::vector<uint8_t>* bytes) {
  bytes->clear();
  lwit::Status s = agent.begin_episode(e.episode.goal.c_str(), e.instructions.data(),
                                       static_cast<int>(e.instructions.size()), ex);
  lwit::AgentStepResult r;
  for (std::size_t i = 0; s.ok() && i < e.frames.size(); ++i) {
    const lwit_io::FrameData& f = e.frames[i];
    if (from_images) {
      const uint8_t* views[lwit::kK];
      for (int k = 0; k < lwit::kK; ++k) views[k] = f.images[k].pixels.data();
      s = agent.step(views, ex, &r);
    } else {
      s = agent.step_detections(f.detections.get(), f.has_center_masks ? f.center_masks.data() : nullptr, ex, &r);
    }
    if (!s.ok()) break;
    append_result(r, bytes);
    if (r.done) break;
  }
  return s;
}

// Caller memory with guard bytes around the part given to the runtime, `offset` bytes past
// a kAlignment boundary: writes outside [data, data + size) show in intact().
class GuardedBuffer {
 public:
  static constexpr std::size_t kGuard = 4096;
  static constexpr uint8_t kPattern = 0xa5;
  GuardedBuffer(std::size_t size, std::size_t offset)
      : storage_(size + offset + 2 * kGuard + lwit::kAlignment, kPattern), size_(size) {
    const std::uintptr_t start = reinterpret_cast<std::uintptr_t>(storage_.data()) + kGuard;
    const std::uintptr_t aligned = (start + lwit::kAlignment - 1) / lwit::kAlignment * lwit::kAlignment;
    data_ = reinterpret_cast<uint8_t*>(aligned + offset);
  }
  uint8_t* data() { return data_; }
  std::size_t size() const { return size_; }
  // No byte outside the given part changed.
  bool intact() const { return intact(size_); }
  // For a runtime given only the first `used` bytes of the part: refills everything after
  // them with the pattern (earlier, larger uses may have written there), and checks it.
  void rearm(std::size_t used) { std::memset(data_ + used, kPattern, static_cast<std::size_t>(end() - (data_ + used))); }
  bool intact(std::size_t used) const { return untouched(storage_.data(), data_) && untouched(data_ + used, end()); }
  // No byte at all changed (the runtime refused the memory without writing to it).
  bool all_untouched() const { return untouched(storage_.data(), storage_.data() + storage_.size()); }

 private:
  const uint8_t* end() const { return storage_.data() + storage_.size(); }
  static bool untouched(const uint8_t* begin, const uint8_t* end) {
    for (const uint8_t* p = begin; p < end; ++p) {
      if (*p != kPattern) return false;
    }
    return true;
  }
  std::vector<uint8_t> storage_;
  uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace agent_runs
