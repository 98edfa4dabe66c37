#include "policy/tokenizer.h"

#include "lwit/sizes.h"

namespace lwit {
namespace {

bool is_word_byte(uint8_t b) {
  return (b >= '0' && b <= '9') || (b >= 'A' && b <= 'Z') || (b >= 'a' && b <= 'z') || b >= 0x80;
}

bool is_single_token(uint8_t b) { return b >= 0x21 && b <= 0x7E && !is_word_byte(b); }

}  // namespace

int tokenize(const char* text, TokenSpan* spans, int max_spans) {
  const uint8_t* s = reinterpret_cast<const uint8_t*>(text);
  int count = 0;
  uint32_t i = 0;
  while (s[i] != 0) {
    uint32_t length = 0;
    if (is_word_byte(s[i])) {
      while (s[i + length] != 0 && is_word_byte(s[i + length])) ++length;
    } else if (is_single_token(s[i])) {
      length = 1;
    } else {  // whitespace or another control byte
      ++i;
      continue;
    }
    if (count < max_spans) spans[count] = TokenSpan{i, length};
    ++count;
    i += length;
  }
  return count;
}

VocabSpecials find_vocab_specials(const ModelFile& model) {
  VocabSpecials sp;
  sp.goal = model.vocab_index("<<goal>>", 8);
  sp.unk = model.vocab_index("<<unk>>", 7);
  if (sp.unk < 0) sp.unk = model.vocab_index("<unk>", 5);
  return sp;
}

Status encode_text(const ModelFile& model, const VocabSpecials& specials, const char* text,
                   bool is_goal, const char* what, char* lower, uint32_t lower_bytes,
                   int32_t* ids, int* id_count, int32_t text_index, UnknownWords* unknown) {
  if (text == nullptr) return Status::Error(StatusCode::kInvalidArgument, "%s is a null pointer", what);
  TokenSpan spans[kTMax];
  const int tokens = tokenize(text, spans, kTMax);
  if (tokens == 0) return Status::Error(StatusCode::kBadInput, "%s is empty (no tokens)", what);
  if (tokens > kTMax) {
    return Status::Error(StatusCode::kBadInput, "%s has %d tokens, at most %d", what, tokens, kTMax);
  }
  int n = 0, found = 0;
  UnknownWords here = *unknown;  // committed on success only
  for (int k = 0; k < tokens; ++k) {
    const TokenSpan sp = spans[k];
    int32_t id = -1;
    if (sp.length <= lower_bytes) {
      for (uint32_t j = 0; j < sp.length; ++j) {
        const char ch = text[sp.offset + j];
        lower[j] = (ch >= 'A' && ch <= 'Z') ? static_cast<char>(ch - 'A' + 'a') : ch;
      }
      id = model.vocab_index(lower, sp.length);
    }
    if (id >= 0) {
      ++found;
      ids[n++] = id;
    } else {
      if (here.count < kMaxUnknownWords) {
        UnknownWord& w = here.words[here.count];
        w.text = text_index;
        w.offset = sp.offset;
        w.length = sp.length;
      }
      ++here.count;
      if (specials.unk >= 0) ids[n++] = specials.unk;
    }
  }
  if (found == 0) {
    return Status::Error(StatusCode::kBadInput, "%s: none of its %d tokens is in the vocabulary",
                         what, tokens);
  }
  if (is_goal && specials.goal >= 0) ids[n++] = specials.goal;
  *id_count = n;
  *unknown = here;
  return Status::Ok();
}

}  // namespace lwit
