// What fuzz_tokenizer and fuzz_begin_episode share: the input as lines, and the tokenizer's
// oracle (the spans lie inside the text, in order, without overlap, none empty).
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "lwit/sizes.h"
#include "policy/tokenizer.h"
#include "status_check.h"

namespace lwit_fuzz {

// The input's lines (a NUL inside a line ends that C string early, as it would for a caller).
inline std::vector<std::string> split_lines(const uint8_t* data, std::size_t size) {
  std::vector<std::string> lines(1);
  for (std::size_t i = 0; i < size; ++i) {
    if (data[i] == '\n') {
      lines.emplace_back();
    } else {
      lines.back().push_back(static_cast<char>(data[i]));
    }
  }
  return lines;
}

inline void check_tokens(const std::string& text) {
  lwit::TokenSpan spans[lwit::kTMax];
  const int n = lwit::tokenize(text.c_str(), spans, lwit::kTMax);
  check(n >= 0, "tokenize: negative count");
  const std::size_t len = std::strlen(text.c_str());
  uint64_t end = 0;
  for (int i = 0; i < n && i < lwit::kTMax; ++i) {
    check(spans[i].length > 0 && spans[i].offset >= end && uint64_t{spans[i].offset} + spans[i].length <= len,
          "tokenize: a span is empty, overlaps the previous one or leaves the text");
    end = uint64_t{spans[i].offset} + spans[i].length;
  }
}

}  // namespace lwit_fuzz
