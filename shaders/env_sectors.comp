#version 460
// `env_sectors`: the N multi-irradiance maps, one workgroup per texel for
// all sectors (sectors.glsl); sector i's tile is rows [i·H, (i+1)·H) of one
// image.
#include "sectors.glsl"

layout(set = 0, binding = 6, rgba32f) uniform writeonly image2D maps;

void main() {
    uvec2 p = gl_WorkGroupID.xy;
    uint lane = gl_LocalInvocationID.x;
    // p is the same for the whole workgroup: no lane leaves before the barriers.
    if (p.x >= pc.map.x || p.y >= pc.map.y) return;
    // A pole row is one normal (prefiltered_dir): the workgroup of its first
    // texel fills the whole row, the others have nothing to do.
    bool pole = p.y == 0u || p.y == pc.map.y - 1u;
    if (pole && p.x > 0u) return;
    integrate_sectors(prefiltered_dir(p, pc.map.xy), lane);
    uint texels = pole ? pc.map.x : 1u;
    for (uint i = lane; i < pc.set.y * texels; i += SECTOR_GROUP) {
        uint s = i / texels;
        imageStore(maps, ivec2(p.x + i % texels, p.y + s * pc.map.y), vec4(sector_total(s), 1.0));
    }
}
