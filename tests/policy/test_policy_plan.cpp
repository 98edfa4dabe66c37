// The policy's memory plan (runtime/policy/policy_plan.h) against what its calls really
// use. A call takes all its workspace before the first compute and refuses a workspace its
// arena cannot fit, so the smallest workspace a call accepts is its arena's high-water
// mark: it must EQUAL the plan (kAlignment-aligned start) and the plan + kAlignment - 1
// (the worst start), whatever the texts and the detections; kPolicyWorkspaceBytes is the
// plan's larger call + kAlignment, rounded up.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <functional>
#include <memory>
#include <vector>

#include "doctest/doctest.h"
#include "lwit/policy.h"
#include "policy/policy_plan.h"
#include "policy_fixture.h"

namespace {

using lwit::policy_plan::kBeginBytes;
using lwit::policy_plan::kStepBytes;

// A kAlignment-aligned buffer of kPolicyWorkspaceBytes + kAlignment; at(offset) starts
// `offset` bytes past an aligned byte.
struct Buffer {
  std::vector<uint8_t> bytes = std::vector<uint8_t>(lwit::kPolicyWorkspaceBytes + 2 * lwit::kAlignment);
  uint8_t* at(std::size_t offset) {
    const auto base = reinterpret_cast<std::uintptr_t>(bytes.data());
    return bytes.data() + (lwit::kAlignment - base % lwit::kAlignment) % lwit::kAlignment + offset;
  }
};

// The smallest size in (0, kPolicyWorkspaceBytes] that `works`, which must work there.
std::size_t smallest(const std::function<bool(std::size_t)>& works) {
  std::size_t lo = 0, hi = lwit::kPolicyWorkspaceBytes;
  REQUIRE(works(hi));
  while (lo + 1 < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    (works(mid) ? hi : lo) = mid;
  }
  return hi;
}

}  // namespace

TEST_CASE("the public workspace size is the plan's") {
  CHECK(lwit::kPolicyWorkspaceBytes == lwit::policy_plan::kRequired);
  CHECK(lwit::kPolicyWorkspaceBytes % lwit::kAlignment == 0);
  CHECK(lwit::kPolicyWorkspaceBytes >= kBeginBytes + lwit::kAlignment - 1);
  CHECK(lwit::kPolicyWorkspaceBytes >= kStepBytes + lwit::kAlignment - 1);
  CHECK(lwit::kPolicyWorkspaceBytes < std::max(kBeginBytes, kStepBytes) + 2 * lwit::kAlignment);
}

TEST_CASE("the smallest workspace begin_episode and step accept is their plan") {
  auto m = policy_test::load_model("policy.lwt");
  lwit::Policy policy;
  REQUIRE(policy.bind(m->model, policy_test::tables_memory().data(), lwit::kPolicyTablesBytes).ok());
  const policy_test::Episode e = policy_test::load_episode("mixed");
  lwit::Executor& ex = lwit::serial_executor();
  auto result = std::make_unique<lwit::PolicyStepResult>();
  Buffer buffer;
  const char* goal = e.goal.c_str();
  const int count = static_cast<int>(e.instruction_ptrs.size());

  // The episode's texts, and a single instruction (the plan does not depend on them).
  for (int texts : {count, 1}) {
    CAPTURE(texts);
    for (std::size_t offset : {std::size_t(0), std::size_t(1)}) {
      CAPTURE(offset);
      const std::size_t want = kBeginBytes + (offset == 0 ? 0 : lwit::kAlignment - offset);
      CHECK(smallest([&](std::size_t size) {
              lwit::Policy p = policy;
              return p.begin_episode(goal, e.instruction_ptrs.data(), texts, buffer.at(offset), size, ex)
                  .ok();
            }) == want);
    }
  }

  REQUIRE(policy.begin_episode(goal, e.instruction_ptrs.data(), count, buffer.at(0),
                               lwit::kPolicyWorkspaceBytes, ex).ok());
  // The episode's first frame, and the same views with no detections.
  std::unique_ptr<lwit::ViewDetections[]> empty(new lwit::ViewDetections[lwit::kK]);
  std::memcpy(empty.get(), e.frames[0].get(), sizeof(lwit::ViewDetections) * lwit::kK);
  for (int k = 0; k < lwit::kK; ++k) empty[k].count = 0;
  const lwit::ViewDetections* frame = e.frames[0].get();
  for (const lwit::ViewDetections* views : {frame, static_cast<const lwit::ViewDetections*>(empty.get())}) {
    for (std::size_t offset : {std::size_t(0), std::size_t(1)}) {
      CAPTURE(offset);
      const std::size_t want = kStepBytes + (offset == 0 ? 0 : lwit::kAlignment - offset);
      CHECK(smallest([&](std::size_t size) {
              lwit::Policy p = policy;
              return p.step(views, buffer.at(offset), size, ex, result.get()).ok();
            }) == want);
    }
  }

  // A whole episode runs in the plan's bytes from an aligned start.
  const std::size_t plan = std::max(kBeginBytes, kStepBytes);
  REQUIRE(policy.begin_episode(goal, e.instruction_ptrs.data(), count, buffer.at(0), plan, ex).ok());
  int steps = 0;
  result->done = false;
  for (std::size_t f = 0; f < e.frames.size() && !result->done; ++f, ++steps) {
    const lwit::Status s = policy.step(e.frames[f].get(), buffer.at(0), plan, ex, result.get());
    REQUIRE_MESSAGE(s.ok(), s.message);
  }
  CHECK(steps > 10);
  MESSAGE("policy plan: begin_episode ", kBeginBytes, " bytes, step ", kStepBytes,
          " bytes; kPolicyWorkspaceBytes ", lwit::kPolicyWorkspaceBytes);
}
