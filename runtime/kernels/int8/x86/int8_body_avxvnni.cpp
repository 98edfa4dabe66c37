// The AVX-VNNI int8 body: 6 x 32 micro-tile (2 chunks of 2 vectors of 8 columns),
// vpdpbusd ymm (VEX). Built with -mavx2 -mavxvnni (int8_bodies.cmake); run only when the
// CPU reports AVX2 and AVX-VNNI (int8_dispatch.cpp).
#define LWIT_INT8_NATIVE_DP 1
#define LWIT_INT8_MR 6
#define LWIT_INT8_NV 2
// The tests compile this file again, vpdpbusd emulated, as a body of another name
// (tests/kernels/int8_bodies_emulated.cpp).
#if !defined(LWIT_INT8_BODY_NAME)
#define LWIT_INT8_BODY_NAME kInt8BodyAvxVnni
#endif
#define LWIT_INT8_BODY_LABEL "avxvnni"
#include "kernels/int8/x86/int8_body_x86.h"
