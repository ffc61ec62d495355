#version 460
// `resolve` writing RGBA16F output; the body is resolve.glsl.
#define RESOLVE_OUTPUT_FORMAT rgba16f
#include "resolve.glsl"
