// The plain NEON int8 body: 4 x 32 micro-tile (2 chunks of 4 vectors of 4 columns), int16
// products of the even and odd bytes, pairwise-added into int32 (sadalp). Every AArch64 CPU.
#define LWIT_INT8_MR 4
#define LWIT_INT8_NV 4
#define LWIT_INT8_BODY_NAME kInt8BodyNeon
#define LWIT_INT8_BODY_LABEL "neon"
#include "kernels/int8/arm/int8_body_arm.h"
