#version 460
// The same integral at arbitrary normals (tests, `dirocc prefilter --at`).
#include "irradiance_integrate.glsl"

layout(local_size_x = 64) in;
layout(std430, set = 0, binding = 3) readonly buffer Normals { vec4 normals[]; };
layout(std430, set = 0, binding = 4) writeonly buffer Values { vec4 values[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.map.w) return;
    vec3 n = map_direction(normalize(normals[i].xyz));
    values[i] = vec4(integrate_irradiance(n), 1.0);
}
