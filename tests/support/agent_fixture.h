// The agent on the full converted model (fixture model_ref) with the concurrent workspace,
// and frame 0 of the heat_potato example episode: what the frame and API tests start from.
// Test-only (allocates; doctest's REQUIRE on failure). Needs lwit_io and the
// LWIT_FIXTURES_DIR / LWIT_SOURCE_DIR definitions of lwit_add_doctest.
#pragma once

#include <doctest/doctest.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "episode.h"
#include "lwit/agent.h"
#include "lwit/mapped_model.h"

namespace lwit_test {

inline std::string model_ref_path() { return std::string(LWIT_FIXTURES_DIR) + "/model/model.lwt"; }

struct AlignedWorkspace {
  void* data = std::aligned_alloc(lwit::kAlignment, lwit::kAgentConcurrentWorkspaceBytes);
  ~AlignedWorkspace() { std::free(data); }
};

struct AgentFixture {
  lwit::MappedModel model;
  AlignedWorkspace ws;
  std::unique_ptr<lwit::Agent> agent{new lwit::Agent()};
  lwit_io::Episode episode;
  lwit_io::FrameData frame;  // frame 0: five 300x300 RGB8 images
  std::vector<const char*> instructions;

  AgentFixture() {
    lwit::Status s = model.open(model_ref_path().c_str());
    REQUIRE_MESSAGE(s.ok(), s.message);
    s = agent->init(model.data(), model.size(), ws.data, lwit::kAgentConcurrentWorkspaceBytes);
    REQUIRE_MESSAGE(s.ok(), s.message);
    std::string error;
    const std::string dir = std::string(LWIT_SOURCE_DIR) + "/examples/episodes/heat_potato";
    REQUIRE_MESSAGE(lwit_io::read_episode(dir, &episode, &error), error);
    REQUIRE_MESSAGE(lwit_io::load_frame(episode, 0, &frame, &error), error);
    for (const std::string& t : episode.instructions) instructions.push_back(t.c_str());
  }
  void begin(lwit::Executor& ex) {
    const lwit::Status s = agent->begin_episode(episode.goal.c_str(), instructions.data(),
                                                static_cast<int>(instructions.size()), ex);
    REQUIRE_MESSAGE(s.ok(), s.message);
  }
};

}  // namespace lwit_test
