#version 460
// `empty_distance`, its first step (along x) from the anisotropic pyramid; the body is empty_distance.glsl.
#define FROM_PYRAMID 1
#define ANISOTROPIC 1
#include "empty_distance.glsl"
