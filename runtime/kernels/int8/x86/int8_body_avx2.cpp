// The AVX2 (no VNNI) int8 body: 4 x 32 micro-tile (2 chunks of 2 vectors of 8 columns),
// even/odd bytes in int16, two vpmaddwd ymm. Built with -mavx2 (int8_bodies.cmake); run
// only when the CPU reports AVX2 (int8_dispatch.cpp).
#define LWIT_INT8_MR 4
#define LWIT_INT8_NV 2
#define LWIT_INT8_BODY_NAME kInt8BodyAvx2
#define LWIT_INT8_BODY_LABEL "avx2"
#include "kernels/int8/x86/int8_body_x86.h"
