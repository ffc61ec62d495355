#version 460
// `env_sectors`: the N multi-irradiance maps, one workgroup per texel for
// all sectors (sectors.glsl); sector i's tile is rows [i·H, (i+1)·H) of one
// image.
#include "sectors.glsl"

layout(set = 0, binding = 5, rgba32f) uniform writeonly image2D maps;

void main() {
    uvec2 p = gl_WorkGroupID.xy;
    uint lane = gl_LocalInvocationID.x;
    // p is the same for the whole workgroup: no lane leaves before the barriers.
    if (p.x >= pc.map.x || p.y >= pc.map.y) return;
    integrate_sectors(prefiltered_dir(p, pc.map.xy), lane);
    for (uint s = lane; s < pc.set.y; s += SECTOR_GROUP) {
        imageStore(maps, ivec2(p.x, p.y + s * pc.map.y), vec4(sector_total(s), 1.0));
    }
}
