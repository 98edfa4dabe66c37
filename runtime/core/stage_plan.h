// A stage's memory, declared once as a table: one row per buffer (or per nested call's
// arena bytes), in the order the stage takes them from its Arena, with the span of the
// stage's steps in which the row is live. constexpr code derives where each row lands
// and the most the stage uses, exactly as Arena allocates them from a kAlignment-aligned
// position: a row starts at the next aligned byte above the rows still live at its first
// step; the stage's bytes end at the last byte of its highest row (not rounded up).
//
// Rows live until kKept are what the stage leaves allocated. The table must be a stack (a
// row taken while another is live is released no later), which stacked() checks at compile
// time.
#pragma once

#include <cstddef>

#include "lwit/sizes.h"

namespace lwit {
namespace stage_plan {

constexpr int kKept = 1 << 30;  // `to` of a row that outlives the stage

struct Row {
  std::size_t bytes;
  int from, to;  // live from step `from` to step `to`, inclusive
};

constexpr std::size_t round_up(std::size_t bytes) { return (bytes + kAlignment - 1) / kAlignment * kAlignment; }
constexpr std::size_t max2(std::size_t a, std::size_t b) { return a > b ? a : b; }

// Offset of row i from the stage's start.
template <std::size_t N>
constexpr std::size_t offset(const Row (&rows)[N], std::size_t i) {
  std::size_t at = 0;
  for (std::size_t j = 0; j < i; ++j) {
    if (rows[j].to >= rows[i].from) at += round_up(rows[j].bytes);
  }
  return at;
}

// The most bytes the stage uses: its arena's high-water mark.
template <std::size_t N>
constexpr std::size_t peak(const Row (&rows)[N]) {
  std::size_t most = 0;
  for (std::size_t i = 0; i < N; ++i) most = max2(most, offset(rows, i) + rows[i].bytes);
  return most;
}

// The bytes the stage leaves allocated (its kept rows; 0 if none).
template <std::size_t N>
constexpr std::size_t kept(const Row (&rows)[N]) {
  std::size_t end = 0;
  for (std::size_t i = 0; i < N; ++i) {
    if (rows[i].to == kKept) end = offset(rows, i) + rows[i].bytes;
  }
  return end;
}

// True if the rows are taken as a stack: in order of their first step, and each row
// released no later than every earlier row live when it is taken.
template <std::size_t N>
constexpr bool stacked(const Row (&rows)[N]) {
  for (std::size_t i = 0; i < N; ++i) {
    if (rows[i].from > rows[i].to) return false;
    for (std::size_t j = 0; j < i; ++j) {
      if (rows[j].from > rows[i].from) return false;
      if (rows[j].to >= rows[i].from && rows[j].to < rows[i].to) return false;
    }
  }
  return true;
}

}  // namespace stage_plan
}  // namespace lwit
