// The NEON dotprod int8 body: 6 x 32 micro-tile (2 chunks of 4 vectors of 4 columns), sdot.
// Built with -march=armv8.2-a+dotprod (int8_bodies.cmake); run only when the CPU reports
// FEAT_DotProd (HWCAP_ASIMDDP, int8_dispatch.cpp).
#define LWIT_INT8_SDOT 1
#define LWIT_INT8_MR 6
#define LWIT_INT8_NV 4
#define LWIT_INT8_BODY_NAME kInt8BodyNeonDot
#define LWIT_INT8_BODY_LABEL "neondot"
#include "kernels/int8/arm/int8_body_arm.h"
