#version 460
// `resolve` writing B10G11R11_UFLOAT output (needs shaderStorageImageExtendedFormats); the body is resolve.glsl.
#define RESOLVE_OUTPUT_FORMAT r11f_g11f_b10f
#include "resolve.glsl"
