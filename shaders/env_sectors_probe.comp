#version 460
// E_s at arbitrary normals (tests, `dirocc prefilter --at`): one workgroup
// per normal (sectors.glsl), values[i·N + s] = E_s(normals[i]).
#include "sectors.glsl"

layout(std430, set = 0, binding = 6) readonly buffer Normals { vec4 normals[]; };
layout(std430, set = 0, binding = 7) writeonly buffer Values { vec4 values[]; };

void main() {
    uint i = gl_WorkGroupID.x;
    uint lane = gl_LocalInvocationID.x;
    if (i >= pc.map.w) return;
    integrate_sectors(normalize(normals[i].xyz), lane);
    for (uint s = lane; s < pc.set.y; s += SECTOR_GROUP) {
        values[i * pc.set.y + s] = vec4(sector_total(s), 1.0);
    }
}
