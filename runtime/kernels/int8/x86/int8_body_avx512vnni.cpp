// The AVX-512 VNNI int8 body: 12 x 32 micro-tile (2 vectors of 16 columns), vpdpbusd zmm.
// Built with -mavx512f -mavx512bw -mavx512vnni (int8_bodies.cmake); run only when the CPU
// reports AVX-512F, BW and VNNI (int8_dispatch.cpp).
#define LWIT_INT8_X86_512 1
#define LWIT_INT8_NATIVE_DP 1
#define LWIT_INT8_MR 12
#define LWIT_INT8_NV 2
// The tests compile this file again, vpdpbusd emulated, as a body of another name
// (tests/kernels/int8_bodies_emulated.cpp).
#if !defined(LWIT_INT8_BODY_NAME)
#define LWIT_INT8_BODY_NAME kInt8BodyAvx512Vnni
#endif
#define LWIT_INT8_BODY_LABEL "avx512vnni"
#include "kernels/int8/x86/int8_body_x86.h"
