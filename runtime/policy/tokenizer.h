// The tokenizer and vocabulary lookup of SPEC section 5. Tokens are (offset, length) spans
// of the caller's text; nothing is copied except one lower-cased token at a time into a
// caller buffer for the lookup.
#pragma once

#include <cstdint>

#include "lwit/model_file.h"
#include "lwit/policy.h"
#include "lwit/status.h"

namespace lwit {

// Longest vocabulary word accepted at bind (the lookup buffer of one lower-cased token).
constexpr uint32_t kMaxWordBytes = 4096;

struct TokenSpan {
  uint32_t offset;
  uint32_t length;
};

// Splits text (NUL-terminated): ASCII letters, digits and bytes >= 0x80 form maximal runs;
// any other printable ASCII character (0x21..0x7E) is a token by itself; whitespace and
// other control bytes separate tokens. Writes at most max_spans spans and returns the
// total number of tokens (which may exceed max_spans: the caller reports the overflow).
int tokenize(const char* text, TokenSpan* spans, int max_spans);

// Vocabulary ids of one text (SPEC section 5): unknown tokens map to <<unk>> / <unk> when
// the vocabulary has one, else are dropped; the goal gets <<goal>> appended when present.
struct VocabSpecials {
  int32_t goal = -1;  // <<goal>>
  int32_t unk = -1;   // <<unk>>, else <unk>
};
VocabSpecials find_vocab_specials(const ModelFile& model);

// Encodes text into ids (capacity kTMax + 1). lower: scratch of lower_bytes bytes (the
// longest vocabulary word; longer tokens cannot match). what names the text in errors
// ("goal", "instruction 3"). Errors: empty, more than kTMax tokens, no word in vocabulary.
// Each unknown token is added to *unknown (count, and its span while there is room) with
// text_index (-1 goal, i instruction i).
Status encode_text(const ModelFile& model, const VocabSpecials& specials, const char* text,
                   bool is_goal, const char* what, char* lower, uint32_t lower_bytes,
                   int32_t* ids, int* id_count, int32_t text_index, UnknownWords* unknown);

}  // namespace lwit
