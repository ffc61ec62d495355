#version 460
// `occupied_box` over the anisotropic pyramid; the body is occupied_box.glsl.
#define ANISOTROPIC 1
#include "occupied_box.glsl"
