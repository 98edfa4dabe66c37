#include "kernels/winograd_conv3x3.h"

#include "kernels/kernel_table.h"
#include "kernels/winograd_body.h"

namespace lwit {
namespace {

#include "kernels/winograd_transforms.h"

// The transform body of the active kernel table (kernels/winograd_body.h); index 0 is F(2,3).
template <int M>
struct Stages {
  void (*weights)(const WeightJob&, int64_t, int64_t);
  void (*input)(const Problem&, int64_t, int64_t);
  void (*output)(const Problem&, int64_t, int64_t);
};

template <int M>
Stages<M> stages() {
  const kernels::WinogradBody& body = *kernels::kernel_table().winograd;
  constexpr int k = M == 2 ? 0 : 1;
  return {body.weights[k], body.input[k], body.output[k]};
}

template <int M>
void transform_weights(int in_c, int out_c, const float* weight, float* u, Executor& ex) {
  const WeightJob job{in_c, out_c, weight, u};
  const Stages<M> st = stages<M>();
  parallel_for(ex, out_c, 1, [&](int64_t begin, int64_t end) { st.weights(job, begin, end); });
}

// M[xi] = U[xi] . V[xi] for the points [begin, end) of a block, each GEMM split over `ex`.
template <int M>
Status point_gemms(const Problem& p, const float* u, int begin, int end, Executor& ex) {
  const Conv2dShape& s = p.s;
  const long v_stride = long(block_point_floats(s.in_c, p.block));
  const long m_stride = long(block_point_floats(s.out_c, p.block));
  const GemmEpilogue none;
  for (int xi = begin; xi < end; ++xi) {
    const Status st = gemm_prepacked_b(s.out_c, p.tiles, s.in_c, u + xi * long(weight_point_floats(s.in_c, s.out_c)),
                                       s.in_c, p.v + xi * v_stride, p.m + xi * m_stride, p.block, none, ex);
    if (!st.ok()) return st;
  }
  return Status::Ok();
}

// One block (p.t0, p.tiles, p.real_tiles set): input transform, the alpha^2 point GEMMs,
// output transform, each split over `ex` (the GEMMs by points when it has threads: one
// barrier, not alpha^2).
template <int M>
Status run_block(const Problem& p, const Stages<M>& stage, const float* u, Executor& ex) {
  constexpr int P = Transforms<M>::kAlpha * Transforms<M>::kAlpha;
  parallel_for(ex, p.s.in_c, 1, [&](int64_t begin, int64_t end) { stage.input(p, begin, end); });
  Status st;
  if (ex.threads() < 2) {
    st = point_gemms<M>(p, u, 0, P, ex);
  } else {
    // A static chunk of points per thread (at most kMaxChunks: 16 or 36 GEMMs are not
    // worth more), each chunk's status kept apart.
    constexpr int kMaxChunks = 8;
    Status chunk_status[kMaxChunks];
    const int chunks = ex.threads() < kMaxChunks ? ex.threads() : kMaxChunks;
    parallel_for(ex, chunks, 1, [&](int64_t begin, int64_t end) {
      for (int64_t c = begin; c < end; ++c)
        chunk_status[c] = point_gemms<M>(p, u, int(c * P / chunks), int((c + 1) * P / chunks), serial_executor());
    });
    for (int c = 0; c < chunks && st.ok(); ++c) st = chunk_status[c];
  }
  if (!st.ok()) return st;
  parallel_for(ex, p.s.out_c, 1, [&](int64_t begin, int64_t end) { stage.output(p, begin, end); });
  return Status::Ok();
}

// Blocks b = first, first + step, ... of the `total` tiles, in p's scratch.
template <int M>
Status run_blocks(Problem p, int total, int first, int step, const Stages<M>& stage, const float* u,
                  Executor& ex) {
  for (p.t0 = first * p.block; p.t0 < total; p.t0 += step * p.block) {
    p.real_tiles = total - p.t0 < p.block ? total - p.t0 : p.block;
    p.tiles = (p.real_tiles + kGemmPanel - 1) / kGemmPanel * kGemmPanel;
    const Status st = run_block<M>(p, stage, u, ex);
    if (!st.ok()) return st;
  }
  return Status::Ok();
}

template <int M>
Status run(const Conv2dShape& s, int batch, const float* input, const float* u,
           const Conv2dEpilogue& ep, float* output, Arena& scratch, Executor& ex) {
  constexpr int P = Transforms<M>::kAlpha * Transforms<M>::kAlpha;
  const std::size_t mark = scratch.mark();
  Problem p;
  p.s = s;
  p.batch = batch;
  p.grid = kernels::WinogradTileGrid{(s.in_h + M - 1) / M, (s.in_w + M - 1) / M};
  p.input = input;
  p.epilogue = &ep;
  p.output = output;
  p.block = winograd_block_tiles(M, s.in_h, s.in_w, batch);
  const int lanes = winograd_lanes(winograd_blocks(M, s.in_h, s.in_w, batch), ex.threads());
  const std::size_t v_bytes = winograd_detail::rounded(sizeof(float) * P * block_point_floats(s.in_c, p.block));
  const std::size_t m_bytes = winograd_detail::rounded(sizeof(float) * P * block_point_floats(s.out_c, p.block));
  Problem lane[kWinogradLanes];
  for (int l = 0; l < lanes; ++l) {
    lane[l] = p;
    lane[l].v = static_cast<float*>(scratch.alloc_bytes(v_bytes));
    lane[l].m = static_cast<float*>(scratch.alloc_bytes(m_bytes));
    if (!lane[l].v || !lane[l].m) {
      scratch.release(mark);
      return Status::Error(StatusCode::kWorkspaceTooSmall,
                           "winograd_conv3x3: needs %zu scratch bytes (%d lanes)",
                           winograd_conv3x3_transformed_scratch_bytes(M, s.in_c, s.out_c, s.in_h, s.in_w,
                                                                      batch, ex.threads()),
                           lanes);
    }
  }
  const int total = grid_count(p.grid) * batch;
  const Stages<M> stage = stages<M>();
  Status st;
  if (lanes == 1) {
    st = run_blocks<M>(lane[0], total, 0, 1, stage, u, ex);
  } else {
    // Lane l: blocks l, l + lanes, ... on this thread alone.
    Status lane_status[kWinogradLanes];
    parallel_for(ex, lanes, 1, [&](int64_t begin, int64_t end) {
      for (int64_t l = begin; l < end; ++l)
        lane_status[l] = run_blocks<M>(lane[l], total, int(l), lanes, stage, u, serial_executor());
    });
    for (int l = 0; l < lanes && st.ok(); ++l) st = lane_status[l];
  }
  scratch.release(mark);
  return st;
}

Status bad_tile(int tile) {
  return Status::Error(StatusCode::kInvalidArgument, "winograd_conv3x3: tile %d is not 2 or 4", tile);
}

}  // namespace

namespace kernels {
const WinogradBody kWinogradBodyPlain = winograd_body("plain");
}  // namespace kernels

bool winograd_conv3x3_applies(const Conv2dShape& s) {
  return s.kernel_h == 3 && s.kernel_w == 3 && s.stride_h == 1 && s.stride_w == 1 &&
         s.pad_h == 1 && s.pad_w == 1 && s.dilation_h == 1 && s.dilation_w == 1;
}

Status winograd_transform_weights(int tile, int in_c, int out_c, const float* weight,
                                  float* transformed, Executor& executor) {
  if (in_c < 1 || out_c < 1 || !weight || !transformed) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "winograd_transform_weights: bad channels %d -> %d or null pointer", in_c,
                         out_c);
  }
  if (tile == 2) {
    transform_weights<2>(in_c, out_c, weight, transformed, executor);
  } else if (tile == 4) {
    transform_weights<4>(in_c, out_c, weight, transformed, executor);
  } else {
    return bad_tile(tile);
  }
  return Status::Ok();
}

Status winograd_conv3x3_transformed(int tile, const Conv2dShape& s, int batch,
                                    const float* input, const float* transformed,
                                    const Conv2dEpilogue& epilogue, float* output, Arena& scratch,
                                    Executor& executor) {
  if (!winograd_conv3x3_applies(s) || s.in_c < 1 || s.out_c < 1 || s.in_h < 1 || s.in_w < 1 ||
      batch < 1 || !input || !transformed || !output) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "winograd_conv3x3: not a 3x3/s1/p1/d1 conv, bad shape or null pointer "
                         "(in %dx%dx%d, out_c %d, kernel %dx%d, stride %d, batch %d)",
                         s.in_c, s.in_h, s.in_w, s.out_c, s.kernel_h, s.kernel_w, s.stride_h, batch);
  }
  if (tile == 2) return run<2>(s, batch, input, transformed, epilogue, output, scratch, executor);
  if (tile == 4) return run<4>(s, batch, input, transformed, epilogue, output, scratch, executor);
  return bad_tile(tile);
}

Status winograd_conv3x3(int tile, const Conv2dShape& s, const float* input, const float* weight,
                        const Conv2dEpilogue& epilogue, float* output, Arena& scratch,
                        Executor& executor) {
  if (tile != 2 && tile != 4) return bad_tile(tile);
  if (!winograd_conv3x3_applies(s) || s.in_c < 1 || s.out_c < 1 || !weight) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "winograd_conv3x3: not a 3x3/s1/p1/d1 conv or null weight");
  }
  const std::size_t mark = scratch.mark();
  float* u = static_cast<float*>(scratch.alloc_bytes(
      winograd_detail::rounded(sizeof(float) * winograd_weight_floats(tile, s.in_c, s.out_c))));
  if (!u) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "winograd_conv3x3: needs %zu scratch bytes",
                         winograd_conv3x3_scratch_bytes(tile, s.in_c, s.out_c, s.in_h, s.in_w,
                                                        executor.threads()));
  }
  Status st = winograd_transform_weights(tile, s.in_c, s.out_c, weight, u, executor);
  if (st.ok()) {
    st = winograd_conv3x3_transformed(tile, s, 1, input, u, epilogue, output, scratch, executor);
  }
  scratch.release(mark);
  return st;
}

}  // namespace lwit
