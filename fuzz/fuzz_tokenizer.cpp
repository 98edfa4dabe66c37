// The tokenizer and the vocabulary lookup (encode_text) on arbitrary text, without the
// policy's compute: fuzz_begin_episode covers the same text through the whole
// begin_episode, but at seconds per input under the sanitizers; this target reaches what
// arbitrary text can reach (the tokens, the lower-casing, the lookup, the unknown words and
// the refusals) at thousands of inputs a second. The input's lines are the goal (first line)
// and instructions; the vocabulary is the fixture policy.lwt's. Oracles besides the
// sanitizers: the token spans (token_check.h); an encoded text has 1..kTMax ids (+1 for the
// goal's <<goal>>), each a vocabulary index; unknown words lie inside their text, in order;
// a refusal is one line and leaves the ids' count and the unknown words as they were.
#include <cstring>
#include <string>
#include <vector>

#include "fuzz_util.h"
#include "lwit/model_file.h"
#include "status_check.h"
#include "token_check.h"

namespace {

struct Vocabulary {
  lwit::ModelFile model;
  lwit::VocabSpecials specials;
};

const Vocabulary& vocabulary() {
  static Vocabulary* v = [] {
    auto* out = new Vocabulary;
    std::size_t size = 0;
    const void* p = lwit_fuzz::map_file(lwit_fuzz::fixtures_dir() + "/policy/policy.lwt", &size);
    lwit::OpenOptions fast;
    fast.verify_data_checksums = false;  // the fixture is the converter's: its checksums held in ctest
    const lwit::Status s = out->model.open(p, size, fast);
    if (!s.ok()) lwit_fuzz::die(std::string("policy/policy.lwt: ") + s.message);
    out->specials = lwit::find_vocab_specials(out->model);
    return out;
  }();
  return *v;
}

void check_encoded(const Vocabulary& v, const std::string& text, bool goal, int count,
                   const int32_t* ids, const lwit::UnknownWords& before, const lwit::UnknownWords& after,
                   int32_t text_index) {
  const int max = lwit::kTMax + (goal ? 1 : 0);
  lwit_fuzz::check(count >= 1 && count <= max, "encode_text: id count outside 1..kTMax (+1 for the goal)");
  for (int i = 0; i < count; ++i) {
    lwit_fuzz::check(ids[i] >= 0 && uint32_t(ids[i]) < v.model.vocab().count, "encode_text: id outside the vocabulary");
  }
  lwit_fuzz::check(after.count >= before.count, "encode_text: the unknown-word count went down");
  uint64_t end = 0;
  for (int32_t i = before.listed(); i < after.listed(); ++i) {
    const lwit::UnknownWord& w = after.words[i];
    lwit_fuzz::check(w.text == text_index && w.length > 0 && w.offset >= end &&
                         uint64_t{w.offset} + w.length <= text.size(),
                     "encode_text: an unknown word is not a span of its text, in order");
    end = uint64_t{w.offset} + w.length;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const Vocabulary& v = vocabulary();
  const std::vector<std::string> lines = lwit_fuzz::split_lines(data, size);
  static char lower[lwit::kMaxWordBytes];
  lwit::UnknownWords unknown;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string& text = lines[i];
    lwit_fuzz::check_tokens(text);
    const bool goal = i == 0;
    const int32_t text_index = goal ? -1 : int32_t(i - 1);
    int32_t ids[lwit::kTMax + 1];
    int count = -7;
    const lwit::UnknownWords before = unknown;
    const lwit::Status s = lwit::encode_text(v.model, v.specials, text.c_str(), goal, goal ? "goal" : "instruction",
                                             lower, sizeof(lower), ids, &count, text_index, &unknown);
    lwit_fuzz::check_status(s, "encode_text");
    if (s.ok()) {
      check_encoded(v, text, goal, count, ids, before, unknown, text_index);
    } else {
      lwit_fuzz::check(count == -7 && std::memcmp(&unknown, &before, sizeof(unknown)) == 0,
                       "a refused encode_text changed its outputs");
    }
  }
  return 0;
}
