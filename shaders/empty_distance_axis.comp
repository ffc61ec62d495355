#version 460
// `empty_distance`, its later steps (along y, then z); the body is empty_distance.glsl.
#define FROM_PYRAMID 0
#define ANISOTROPIC 0
#include "empty_distance.glsl"
