#version 460
// E_s at arbitrary normals (tests, `dirocc prefilter --at`): one invocation
// per (normal, sector), values[i·N + s] = E_s(normals[i]).
#include "sectors.glsl"

layout(local_size_x = 64) in;
layout(std430, set = 0, binding = 4) readonly buffer Normals { vec4 normals[]; };
layout(std430, set = 0, binding = 5) writeonly buffer Values { vec4 values[]; };

void main() {
    uint k = gl_GlobalInvocationID.x;
    uint i = k / pc.set.y, s = k % pc.set.y;
    if (i >= pc.map.w) return;
    values[k] = vec4(integrate_sector(normalize(normals[i].xyz), s), 1.0);
}
