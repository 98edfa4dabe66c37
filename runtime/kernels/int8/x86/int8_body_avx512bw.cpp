// The AVX-512BW (no VNNI) int8 body: 8 x 32 micro-tile (2 vectors of 16 columns), even/odd
// bytes in int16, two vpmaddwd zmm. Built with -mavx512f -mavx512bw (int8_bodies.cmake);
// run only when the CPU reports AVX-512F and BW (int8_dispatch.cpp).
#define LWIT_INT8_X86_512 1
#define LWIT_INT8_MR 8
#define LWIT_INT8_NV 2
#define LWIT_INT8_BODY_NAME kInt8BodyAvx512Bw
#define LWIT_INT8_BODY_LABEL "avx512bw"
#include "kernels/int8/x86/int8_body_x86.h"
