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
#include "policy/tokenizer.h"
#include "status_check.h"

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

void check_tokens(const std::string& text) {
  lwit::TokenSpan spans[lwit::kTMax];
  const int n = lwit::tokenize(text.c_str(), spans, lwit::kTMax);
  lwit_fuzz::check(n >= 0, "tokenize: negative count");
  const std::size_t len = std::strlen(text.c_str());
  uint64_t end = 0;
  for (int i = 0; i < n && i < lwit::kTMax; ++i) {
    lwit_fuzz::check(spans[i].length > 0 && spans[i].offset >= end &&
                         uint64_t{spans[i].offset} + spans[i].length <= len,
                     "tokenize: a span is empty, overlaps the previous one or leaves the text");
    end = uint64_t{spans[i].offset} + spans[i].length;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  Bound& b = bound();
  // Lines of the input (a NUL inside a line ends that C string early, as it would for a caller).
  std::vector<std::string> lines(1);
  for (std::size_t i = 0; i < size; ++i) {
    if (data[i] == '\n') {
      lines.emplace_back();
    } else {
      lines.back().push_back(static_cast<char>(data[i]));
    }
  }
  std::vector<const char*> instructions;
  for (std::size_t i = 1; i < lines.size(); ++i) instructions.push_back(lines[i].c_str());
  for (const std::string& l : lines) check_tokens(l);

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
