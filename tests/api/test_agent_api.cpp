// The integrator-facing API of lwit::Agent on the full converted model (fixture model_ref):
// MappedModel and its errors, the model-buffer alignment rule, NUL-terminated names, which
// words are unknown, per-stage timings, and detect() + step_detections() against step().
#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "agent_fixture.h"
#include "alloc_counter.h"
#include "episode.h"
#include "lwit/agent.h"
#include "lwit/mapped_model.h"
#include "lwit/thread_pool.h"

namespace {

const std::string kModel = lwit_test::model_ref_path();
using Workspace = lwit_test::AlignedWorkspace;

bool has(const lwit::Status& s, const std::string& text) { return std::string(s.message).find(text) != std::string::npos; }

// The fixture with frame 0's views as packed RGB8 Frames.
struct Fixture : lwit_test::AgentFixture {
  lwit::Frame views[lwit::kK];
  Fixture() {
    for (int k = 0; k < lwit::kK; ++k) views[k] = lwit::model_frame(frame.images[k].pixels.data());
  }
};

}  // namespace

TEST_CASE("MappedModel: clear errors naming the path; the alignment rule for caller buffers") {
  lwit::MappedModel m;
  lwit::Status s = m.open("/nonexistent/model.lwt");
  CHECK(s.code == lwit::StatusCode::kInvalidArgument);
  CHECK_MESSAGE(has(s, "/nonexistent/model.lwt: cannot open: No such file or directory"), s.message);
  CHECK(!m.is_open());
  s = m.open(LWIT_SOURCE_DIR);
  CHECK_MESSAGE(has(s, ": not a regular file"), s.message);
  const std::string empty = std::string(LWIT_FIXTURES_DIR) + "/empty_model_for_test_agent_api.lwt";
  std::FILE* f = std::fopen(empty.c_str(), "wb");
  REQUIRE(f);
  std::fclose(f);
  s = m.open(empty.c_str());
  CHECK(s.code == lwit::StatusCode::kBadModel);
  CHECK_MESSAGE(has(s, ": file is empty"), s.message);
  std::remove(empty.c_str());
  CHECK(m.open(nullptr).code == lwit::StatusCode::kInvalidArgument);

  s = m.open(kModel.c_str());
  REQUIRE_MESSAGE(s.ok(), s.message);
  CHECK(lwit::model_buffer_aligned(m.data()));
  // The same bytes one byte off the 64-byte grid are refused with the rule in the message.
  std::vector<uint8_t> copy(m.size() + 2 * lwit::kAlignment);
  uint8_t* odd = copy.data() + (lwit::kAlignment - reinterpret_cast<std::uintptr_t>(copy.data()) % lwit::kAlignment) + 1;
  std::memcpy(odd, m.data(), m.size());
  CHECK(!lwit::model_buffer_aligned(odd));
  Workspace ws;
  std::unique_ptr<lwit::Agent> agent(new lwit::Agent());
  s = agent->init(odd, m.size(), ws.data, lwit::kAgentWorkspaceBytes);
  CHECK(s.code == lwit::StatusCode::kInvalidArgument);
  CHECK_MESSAGE(has(s, "not 64-byte aligned"), s.message);
  m.close();
  CHECK(!m.is_open());
}

TEST_CASE("action_name / object_name: the metadata's names, NUL-terminated; \"\" out of range") {
  Fixture fx;
  const lwit::ModelFile& model = fx.agent->model();
  for (int i = 0; i < lwit::kActions; ++i) {
    const lwit::StringList& l = model.action_names();
    CHECK(std::string(fx.agent->action_name(i)) == std::string(l.str(i), l.len(i)));
    CHECK(static_cast<int>(fx.agent->action_kind(i)) == model.action_kinds()[i]);
  }
  for (int i = 0; i < lwit::kC; ++i) {
    const lwit::StringList& l = model.class_names();
    CHECK(std::string(fx.agent->object_name(i)) == std::string(l.str(i), l.len(i)));
  }
  CHECK(std::string(fx.agent->action_name(lwit::kActions)) == "");
  CHECK(std::string(fx.agent->object_name(-1)) == "");
  lwit::Agent fresh;
  CHECK(std::string(fresh.action_name(0)) == "");
}

TEST_CASE("begin_episode reports which words are unknown, as spans of the caller's text") {
  Fixture fx;
  lwit::Executor& ex = lwit::serial_executor();
  const char* goal = "Heat the Zqxjv potato";
  const char* instr[] = {"pick up the potato", "walk to the blorfo and xyzzyq it"};
  lwit::UnknownWords words;
  lwit::Status s = fx.agent->begin_episode(goal, instr, 2, ex, &words);
  REQUIRE_MESSAGE(s.ok(), s.message);
  REQUIRE(words.count == 3);
  REQUIRE(words.listed() == 3);
  const auto word = [&](int i) {
    const lwit::UnknownWord& w = words.words[i];
    const char* text = w.text < 0 ? goal : instr[w.text];
    return std::to_string(w.text) + ":" + std::string(text + w.offset, w.length);
  };
  CHECK(word(0) == "-1:Zqxjv");
  CHECK(word(1) == "1:blorfo");
  CHECK(word(2) == "1:xyzzyq");
  int count = -1;
  REQUIRE(fx.agent->begin_episode(goal, instr, 2, ex, &count).ok());
  CHECK(count == 3);
  // More unknown words than the table holds: all counted, the first kMaxUnknownWords listed.
  std::string many;
  for (int i = 0; i < 90; ++i) many += "qq" + std::to_string(i) + " ";
  many += "potato";
  const char* one[] = {many.c_str()};
  REQUIRE(fx.agent->begin_episode("heat the potato", one, 1, ex, &words).ok());
  CHECK(words.count == 90);  // "qq<n>" is one token: letters and digits form one run
  CHECK(words.listed() == lwit::kMaxUnknownWords);
  CHECK(std::string(many.c_str() + words.words[0].offset, words.words[0].length) == "qq0");
}

TEST_CASE("timings, and detect() + step_detections() give step()'s detections and policy records") {
  REQUIRE(lwit_test::allocation_counting_works());
  Fixture fx;
  lwit::ThreadPool pool(2);
  for (lwit::Executor* ex : {static_cast<lwit::Executor*>(&pool), &lwit::serial_executor()}) {
    CAPTURE(ex->threads());
    fx.begin(*ex);
    lwit::AgentStepResult r;
    lwit::Status s = fx.agent->step(fx.views, *ex, &r);
    REQUIRE_MESSAGE(s.ok(), s.message);
    const lwit::AgentTimings& t = r.timings;
    for (int k = 0; k < lwit::kK; ++k) CHECK(t.detector_ms[k] > 0);
    CHECK(t.policy_ms > 0);
    CHECK((t.mask_ms > 0) == r.has_mask);
    CHECK(t.total_ms >= t.detection_ms + t.policy_ms + t.mask_ms);
    // Copy what the next calls overwrite.
    std::vector<lwit::ViewDetections> stepped(r.views, r.views + lwit::kK);
    const lwit::PolicyStepResult policy = *r.policy;
    std::vector<uint8_t> mask(r.mask, r.mask + (r.has_mask ? lwit::kH * lwit::kW : 0));
    const int object_det = r.object_det;

    std::vector<lwit::ViewDetections> views(lwit::kK);
    std::vector<float> masks(lwit::kDetectMasksBytes / sizeof(float));
    lwit::AgentTimings dt;
    int64_t allocations = -1;
    {
      lwit_test::AllocationCounter counter;
      s = fx.agent->detect(fx.views, *ex, views.data(), masks.data(), &dt);
      allocations = counter.count();
    }
    REQUIRE_MESSAGE(s.ok(), s.message);
    CHECK(allocations == 0);
    CHECK(std::memcmp(views.data(), stepped.data(), sizeof(lwit::ViewDetections) * lwit::kK) == 0);
    CHECK(dt.policy_ms == 0);
    CHECK((dt.mask_ms > 0) == (views[lwit::kCenter].count > 0));

    fx.begin(*ex);
    lwit::AgentStepResult b;
    s = fx.agent->step_detections(views.data(), masks.data(), *ex, &b);
    REQUIRE_MESSAGE(s.ok(), s.message);
    CHECK(b.timings.detection_ms == 0);
    CHECK(b.timings.policy_ms > 0);
    CHECK(b.action == policy.action);
    CHECK(b.object_det == object_det);
    CHECK(std::memcmp(b.policy, &policy, sizeof(policy)) == 0);
    REQUIRE(b.has_mask == !mask.empty());
    if (b.has_mask) {
      // detect()'s masks come from the batched mask head (all_masks), step()'s from mask_for:
      // the same up to the last bits, so the binary masks differ only where the probability
      // is within 1e-5 of the threshold.
      const float* p = masks.data() + static_cast<std::size_t>(object_det) * lwit::kH * lwit::kW;
      int differ = 0, off_threshold = 0;
      for (int i = 0; i < lwit::kH * lwit::kW; ++i) {
        if (b.mask[i] == mask[i]) continue;
        ++differ;
        if (p[i] < 0.5f - 1e-5f || p[i] > 0.5f + 1e-5f) ++off_threshold;
      }
      MESSAGE("mask pixels differing from step(): ", differ);
      CHECK(off_threshold == 0);
    }
  }
  // Refusals: a frame of another size; no views.
  lwit::ViewDetections* none = nullptr;
  CHECK(has(fx.agent->detect(fx.views, lwit::serial_executor(), none), "views is null"));
  lwit::Frame bad[lwit::kK];
  std::memcpy(bad, fx.views, sizeof(bad));
  bad[3].width = 320;
  bad[3].stride = 320 * 3;
  std::vector<lwit::ViewDetections> views(lwit::kK);
  CHECK(has(fx.agent->detect(bad, lwit::serial_executor(), views.data()), "frame 3 (up) is 320x300"));
}
