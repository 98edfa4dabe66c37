// The tokenizer and Policy::begin_episode on arbitrary text: the input's lines are the goal
// (first line) and the instructions (the others; 0 or more than kLMax of them are refused).
// The policy is the fixture policy.lwt, bound once. Oracles besides the sanitizers: the
// tokenizer's spans lie inside the text, in order, without overlap; a refused
// begin_episode leaves the episode state byte for byte as it was.
#include <cstring>
#include <string>
#include <vector>

#include "fuzz_util.h"
#include "lwit/executor.h"
#include "lwit/policy.h"
#include "status_check.h"
#include "token_check.h"

namespace {

struct Bound {
  lwit::ModelFile model;
  lwit::Policy policy;  // with an episode begun: the state a refusal must keep
  std::vector<uint8_t> tables = std::vector<uint8_t>(lwit::kPolicyTablesBytes);
  std::vector<uint8_t> workspace = std::vector<uint8_t>(lwit::kPolicyWorkspaceBytes);
};

Bound& bound() {
  static Bound* b = [] {
    auto* out = new Bound;
    std::size_t size = 0;
    const void* p = lwit_fuzz::map_file(lwit_fuzz::fixtures_dir() + "/policy/policy.lwt", &size);
    lwit::OpenOptions fast;
    fast.verify_data_checksums = false;  // the fixture is the converter's: its checksums held in ctest
    lwit::Status s = out->model.open(p, size, fast);
    if (s.ok()) s = out->policy.bind(out->model, out->tables.data(), out->tables.size());
    const char* instr[] = {"Go to the sink."};
    if (s.ok()) {
      s = out->policy.begin_episode("Put a mug in the sink.", instr, 1, out->workspace.data(),
                                    out->workspace.size(), lwit::serial_executor());
    }
    if (!s.ok()) lwit_fuzz::die(std::string("policy/policy.lwt: ") + s.message);
    return out;
  }();
  return *b;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  Bound& b = bound();
  const std::vector<std::string> lines = lwit_fuzz::split_lines(data, size);
  std::vector<const char*> instructions;
  for (std::size_t i = 1; i < lines.size(); ++i) instructions.push_back(lines[i].c_str());
  for (const std::string& l : lines) lwit_fuzz::check_tokens(l);

  lwit::Policy policy = b.policy;  // shares the tables (read only)
  const int count = static_cast<int>(instructions.size());
  int unknown = -1;
  const lwit::Status s = policy.begin_episode(lines[0].c_str(), count ? instructions.data() : nullptr, count,
                                              b.workspace.data(), b.workspace.size(),
                                              lwit::serial_executor(), &unknown);
  lwit_fuzz::check_status(s, "Policy::begin_episode");
  if (s.ok()) {
    lwit_fuzz::check(unknown >= 0, "begin_episode: negative unknown-word count");
    const lwit::PolicyEpisodeState& st = policy.state();
    lwit_fuzz::check(st.active && !st.done && st.instruction_count == count && st.instr == 0,
                     "begin_episode: the new episode state is not at its start");
  } else {
    lwit_fuzz::check(std::memcmp(&policy.state(), &b.policy.state(), sizeof(lwit::PolicyEpisodeState)) == 0,
                     "a refused begin_episode changed the episode state");
  }
  return 0;
}
