// The goal and instruction encoders: a 2-layer torch.nn.LSTM(E, d) over the embedded
// tokens, from zero states; the result is the last layer's hidden state after the last
// token. Several texts (the instructions) are encoded together, one token position at a
// time, so that each weight matrix is read once per position for all of them; every
// sequence gets exactly the numbers it would get alone (no padding effects).
#pragma once

#include <cstdint>

#include "core/arena.h"
#include "lwit/executor.h"
#include "lwit/policy.h"

namespace lwit {

constexpr int kMaxSequences = kLMax;

// Bytes of scratch encode_sequences() takes from the arena (released before it returns).
constexpr std::size_t kLanguageEncoderScratchBytes =
    (4 * kMaxSequences * kD + kMaxSequences * kE + 2 * kMaxSequences * 4 * kD) * sizeof(float) +
    7 * kAlignment;

// out[i * kD ..] = encoder(ids[i][0..counts[i])) for i < n (1 <= n <= kMaxSequences,
// counts >= 1, ids valid vocabulary indices). kWorkspaceTooSmall when the arena has less
// than kLanguageEncoderScratchBytes, kInvalidArgument for n out of range.
Status encode_sequences(const PolicyWeights& w, const PolicyWeights::Lstm* layers,
                        const int32_t* const* ids, const int* counts, int n, float* out,
                        Arena& scratch, Executor& executor);

}  // namespace lwit
