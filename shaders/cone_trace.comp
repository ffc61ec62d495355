#version 460
// `cone_trace` over the isotropic pyramid, hardware trilinear; the body is cone_trace.glsl.
#define ANISOTROPIC 0
#define EXACT_FILTER 0
#include "cone_trace.glsl"
