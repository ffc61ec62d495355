#version 460
// Reads every tile of a stacked prefiltered map (the sector maps) at
// arbitrary normals, as the resolve will: values[i·N + s] = E_s(normals[i]).
#include "common.glsl"

layout(local_size_x = 64) in;
layout(set = 0, binding = 0) uniform sampler2D map;
layout(std430, set = 0, binding = 1) readonly buffer Normals { vec4 normals[]; };
layout(std430, set = 0, binding = 2) writeonly buffer Values { vec4 values[]; };

layout(push_constant) uniform Push {
    uvec4 count; // normals, tiles
} pc;

void main() {
    uint k = gl_GlobalInvocationID.x;
    uint i = k / pc.count.y, s = k % pc.count.y;
    if (i >= pc.count.x) return;
    values[k] = vec4(sample_prefiltered_tile(map, normalize(normals[i].xyz), s, pc.count.y), 1.0);
}
