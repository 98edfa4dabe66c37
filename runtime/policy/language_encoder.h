// The goal and instruction encoders: a 2-layer torch.nn.LSTM(E, d) over the embedded
// tokens, from zero states; the result is the last layer's hidden state after the last
// token. Several texts (the instructions) are encoded together, one token position at a
// time, so that each weight matrix is read once per position for all of them; every
// sequence gets exactly the numbers it would get alone (no padding effects).
#pragma once

#include <cstdint>

#include "lwit/executor.h"
#include "lwit/policy.h"

namespace lwit {

constexpr int kMaxSequences = kLMax;

// encode_sequences' scratch, carved for it by its caller (begin_episode's plan), so that the
// stage cannot fail: both layers' states, one position's embeddings and the gates.
struct LanguageEncoderScratch {
  alignas(kAlignment) float h0[kMaxSequences * kD];
  alignas(kAlignment) float c0[kMaxSequences * kD];
  alignas(kAlignment) float h1[kMaxSequences * kD];
  alignas(kAlignment) float c1[kMaxSequences * kD];
  alignas(kAlignment) float x[kMaxSequences * kE];
  alignas(kAlignment) float gates[kMaxSequences * 4 * kD];
  alignas(kAlignment) float gates_ih[kMaxSequences * 4 * kD];
};

// order[0..n): the sequences longest first (stable), so that those still running at
// position t are a prefix.
void longest_first(const int* counts, int n, int* order);

// out[i * kD ..] = encoder(ids[i][0..counts[i])) for i < n. The caller guarantees
// 1 <= n <= kMaxSequences, counts >= 1 and valid vocabulary indices (begin_episode checks
// the texts and the instruction count first).
void encode_sequences(const PolicyWeights& w, const PolicyWeights::Lstm* layers,
                      const int32_t* const* ids, const int* counts, int n, float* out,
                      LanguageEncoderScratch* scratch, Executor& executor);

}  // namespace lwit
