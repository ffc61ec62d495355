#version 460
// `cone_trace` over the anisotropic pyramid; the body is cone_trace.glsl.
#define ANISOTROPIC 1
#include "cone_trace.glsl"
