#version 460
// `cone_trace` over the anisotropic pyramid, exact filter; the body is cone_trace.glsl.
#define ANISOTROPIC 1
#define EXACT_FILTER 1
#include "cone_trace.glsl"
