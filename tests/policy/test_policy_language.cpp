// Tokenizer and vocabulary lookup (SPEC section 5): hand-checked tokenizer cases, and the
// encodings of the Python reference (tokenizer_cases.json) under a vocabulary with
// <<goal>>/<<unk>> and one without.
#include <cstring>
#include <string>
#include <vector>

#include "doctest/doctest.h"
#include "policy/tokenizer.h"
#include "policy_fixture.h"

namespace {

std::vector<std::string> tokens_of(const char* text) {
  lwit::TokenSpan spans[64];
  const int n = lwit::tokenize(text, spans, 64);
  std::vector<std::string> out;
  for (int i = 0; i < n && i < 64; ++i) out.emplace_back(text + spans[i].offset, spans[i].length);
  return out;
}

using V = std::vector<std::string>;

}  // namespace

TEST_CASE("tokenizer splits as SPEC section 5 says") {
  CHECK(tokens_of("Pick UP the Apple") == V{"Pick", "UP", "the", "Apple"});  // lower-cased at lookup
  CHECK(tokens_of("apple, then go!") == V{"apple", ",", "then", "go", "!"});
  CHECK(tokens_of("turn 90 degrees 2x") == V{"turn", "90", "degrees", "2x"});
  CHECK(tokens_of("caf\xc3\xa9 \xc3\x89T\xc3\x89") == V{"caf\xc3\xa9", "\xc3\x89T\xc3\x89"});
  CHECK(tokens_of("  a \t\t b\n\r\n c   ") == V{"a", "b", "c"});
  CHECK(tokens_of("don't") == V{"don", "'", "t"});
  CHECK(tokens_of("...") == V{".", ".", "."});
  CHECK(tokens_of("a\x01" "b\x7f" "c") == V{"a", "b", "c"});  // control bytes separate
  CHECK(tokens_of("").empty());
  CHECK(tokens_of(" \t\n").empty());
  lwit::TokenSpan spans[2];
  CHECK(lwit::tokenize("a b c d", spans, 2) == 4);  // counts past the capacity
}

TEST_CASE("encodings match the Python reference for both vocabularies") {
  auto with_specials = policy_test::load_model("policy.lwt");
  auto without = policy_test::load_model("vocab_nounk.lwt");
  lwit_io::JsonDocument doc;
  std::string error;
  REQUIRE_MESSAGE(lwit_io::read_json_file(policy_test::fixtures_dir() + "/tokenizer_cases.json",
                                          &doc, &error), error);
  const lwit_io::JsonValue cases = doc.root();
  REQUIRE(cases.size() >= 10);
  const lwit::VocabSpecials sp1 = lwit::find_vocab_specials(with_specials->model);
  const lwit::VocabSpecials sp2 = lwit::find_vocab_specials(without->model);
  CHECK(sp1.goal >= 0);
  CHECK(sp1.unk >= 0);
  CHECK(sp2.goal == -1);
  CHECK(sp2.unk == -1);
  for (lwit_io::JsonValue c : cases.elements()) {
    const std::string text = c.find("text").string();
    const bool goal = c.find("goal").boolean();
    CAPTURE(text);
    for (int v = 0; v < 2; ++v) {
      const lwit::ModelFile& model = v == 0 ? with_specials->model : without->model;
      const char* suffix = v == 0 ? "" : "_nounk";
      char lower[64];
      int32_t ids[lwit::kTMax + 1];
      int count = 0;
      lwit::UnknownWords unknown;
      const lwit::Status st = lwit::encode_text(model, v == 0 ? sp1 : sp2, text.c_str(), goal, "text",
                                                lower, sizeof(lower), ids, &count, 3, &unknown);
      const lwit_io::JsonValue want = c.find(std::string("ids") + suffix);
      CAPTURE(suffix);
      if (want.is_null()) {
        CHECK(!st.ok());
        CAPTURE(st.message);
        CAPTURE(c.find(std::string("error") + suffix).string());
        continue;
      }
      REQUIRE_MESSAGE(st.ok(), st.message);
      std::vector<int> got(ids, ids + count), expected;
      for (lwit_io::JsonValue id : want.elements()) expected.push_back(static_cast<int>(id.number()));
      CHECK(got == expected);
      CHECK(unknown.count == static_cast<int>(c.find(std::string("unknown") + suffix).number()));
      // Each listed word is a span of the text that is not in the vocabulary.
      for (int i = 0; i < unknown.listed(); ++i) {
        const lwit::UnknownWord& w = unknown.words[i];
        CHECK(w.text == 3);
        REQUIRE(w.offset + w.length <= text.size());
        std::string word = text.substr(w.offset, w.length);
        for (char& ch : word) ch = (ch >= 'A' && ch <= 'Z') ? static_cast<char>(ch - 'A' + 'a') : ch;
        CHECK(model.vocab_index(word.c_str(), w.length) < 0);
      }
    }
  }
}
