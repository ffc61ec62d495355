#version 460
// light_extract: the residual environment's prefilter tables, on the GPU.
// The analysis (src/env/lights.rs) labels every texel with the light it
// belongs to, if any, and gives each light the surrounding level its texels
// are filled with. This pass applies that fill and rebuilds what the
// prefilters read: L·dω per texel and both levels of the block table.
// One invocation per block, coarse blocks first, then fine ones. The fine
// blocks tile the map exactly once, so they also write the per-texel table.
// The block cones are geometry only and are copied from the source's table.
#include "env_tables.glsl"

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = 0) readonly buffer SourceBlocks { Block source_blocks[]; };
layout(std430, set = 0, binding = 1) readonly buffer Angles { vec4 angles[]; };
layout(std430, set = 0, binding = 2) readonly buffer SourceWeighted { vec4 source_weighted[]; };
// 0: the texel stays; i > 0: it belonged to light i − 1.
layout(std430, set = 0, binding = 3) readonly buffer Labels { uint labels[]; };
// Per light: the fill radiance (rgb).
layout(std430, set = 0, binding = 4) readonly buffer Fills { vec4 fills[]; };
layout(std430, set = 0, binding = 5) writeonly buffer Blocks { Block blocks[]; };
layout(std430, set = 0, binding = 6) writeonly buffer Weighted { vec4 weighted[]; };

layout(push_constant) uniform Push {
    uvec4 env;   // width, height, coarse blocks x, coarse blocks y
    uvec4 fine;  // fine blocks x, fine blocks y
} pc;

void main() {
    uint b = gl_GlobalInvocationID.x;
    uint coarse = pc.env.z * pc.env.w;
    if (b >= coarse + pc.fine.x * pc.fine.y) return;
    bool is_fine = b >= coarse;
    uint side = is_fine ? FINE : COARSE;
    uint across = is_fine ? pc.fine.x : pc.env.z;
    uint index = is_fine ? b - coarse : b;
    uvec2 origin = uvec2(index % across, index / across) * side;
    uint w = pc.env.x, h = pc.env.y;
    vec3 d_r = vec3(0.0), d_g = vec3(0.0), d_b = vec3(0.0);
    for (uint y = origin.y; y < min(origin.y + side, h); ++y) {
        vec4 row = angles[y];
        for (uint x = origin.x; x < min(origin.x + side, w); ++x) {
            uint i = y * w + x;
            uint label = labels[i];
            vec3 v = label == 0u ? source_weighted[i].rgb : fills[label - 1u].rgb * row.z;
            if (is_fine) {
                weighted[i] = vec4(v, 0.0);
            }
            vec3 l = angle_dir(row, angles[h + x].xy);
            d_r += l * v.r;
            d_g += l * v.g;
            d_b += l * v.b;
        }
    }
    blocks[b] = Block(vec4(d_r, 0.0), vec4(d_g, 0.0), vec4(d_b, 0.0), source_blocks[b].cone);
}
