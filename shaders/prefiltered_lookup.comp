#version 460
// Reads a prefiltered map at arbitrary normals exactly as the resolve does
// (tests, and `dirocc prefilter --at` later).
#include "common.glsl"

layout(local_size_x = 64) in;
layout(set = 0, binding = 0) uniform sampler2D map;
layout(std430, set = 0, binding = 1) readonly buffer Normals { vec4 normals[]; };
layout(std430, set = 0, binding = 2) writeonly buffer Values { vec4 values[]; };

layout(push_constant) uniform Push {
    uvec4 count;
} pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count.x) return;
    values[i] = vec4(sample_prefiltered(map, normalize(normals[i].xyz)), 1.0);
}
