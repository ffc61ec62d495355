#version 460
// `occupied_box` over the isotropic pyramid; the body is occupied_box.glsl.
#define ANISOTROPIC 0
#include "occupied_box.glsl"
