#version 460
// `env_sectors`: the N multi-irradiance maps, one invocation per texel and
// sector (z); sector i's tile is rows [i·H, (i+1)·H) of one image.
#include "sectors.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 4, rgba32f) uniform writeonly image2D maps;

void main() {
    uvec3 p = gl_GlobalInvocationID;
    if (p.x >= pc.map.x || p.y >= pc.map.y || p.z >= pc.set.y) return;
    vec3 e = integrate_sector(prefiltered_dir(p.xy, pc.map.xy), p.z);
    imageStore(maps, ivec2(p.x, p.y + p.z * pc.map.y), vec4(e, 1.0));
}
