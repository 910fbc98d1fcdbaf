/* The lane core for AVX512: 8 lanes (lanes.h). Built only where setup.py found GCC on
 * x86-64 with glibc's vector math library; the target attribute, not a build flag, selects the
 * instruction set, so the rest of the extension runs on any x86-64. no-trapping-math lets GCC
 * vectorize ceil (it changes no value: the core never reads the floating-point flags). */
#ifdef AMCG_LANE_BUILD
#pragma GCC optimize("O3", "no-trapping-math")
#pragma GCC target("avx512f,avx512dq")
#define AMCG_LANES 8
#define AMCG_LANE_ISA(name) name##_avx512
#include "amcg_lane_registry.c"
#include "lane_driver.c"
#else
typedef int amcg_no_lanes_avx512; /* ISO C forbids an empty translation unit */
#endif
