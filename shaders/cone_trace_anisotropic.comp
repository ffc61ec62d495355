#version 460
// `cone_trace` over the anisotropic pyramid, hardware trilinear; the body is cone_trace.glsl.
#define ANISOTROPIC 1
#define EXACT_FILTER 0
#include "cone_trace.glsl"
