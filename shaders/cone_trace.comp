#version 460
// `cone_trace` over the isotropic pyramid; the body is cone_trace.glsl.
#define ANISOTROPIC 0
#include "cone_trace.glsl"
