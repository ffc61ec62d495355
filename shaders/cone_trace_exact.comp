#version 460
// `cone_trace` over the isotropic pyramid, exact filter; the body is cone_trace.glsl.
#define ANISOTROPIC 0
#define EXACT_FILTER 1
#include "cone_trace.glsl"
