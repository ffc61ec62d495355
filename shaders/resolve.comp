#version 460
// `resolve` writing RGBA32F: the CLI's and a host's default output; the body is resolve.glsl.
#define RESOLVE_OUTPUT_FORMAT rgba32f
#include "resolve.glsl"
