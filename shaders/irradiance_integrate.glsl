// E(n) = Σ_texels L(l) max(n·l, 0) dω over the env texel centres, exactly
// the sum the f64 reference computes, accelerated by a block table built on
// the CPU (src/passes/env_irradiance.rs): for a block of texels that lies
// wholly above n's horizon the sum is linear in n, Σ L dω (n·l) = n·D, so one
// dot product replaces the block; wholly below contributes 0; only blocks
// that straddle the horizon are summed texel by texel.
#include "common.glsl"

struct Block {
    vec4 d_r;  // xyz: Σ L_r dω l over the block's texels
    vec4 d_g;
    vec4 d_b;
    vec4 cone; // xyz: unit axis, w: sin of the angle that covers every texel centre
};

layout(set = 0, binding = 0) uniform sampler2D env_map;
layout(std430, set = 0, binding = 1) readonly buffer Blocks { Block blocks[]; };

layout(push_constant) uniform Push {
    uvec4 env;   // width, height, block size, block count x
    uvec4 map;   // width, height, block count y, count of probe normals
} pc;

vec3 integrate_block(vec3 n, uint bx, uint by) {
    uint w = pc.env.x, h = pc.env.y, bs = pc.env.z;
    vec3 sum = vec3(0.0);
    uint y1 = min((by + 1u) * bs, h);
    uint x1 = min((bx + 1u) * bs, w);
    for (uint y = by * bs; y < y1; ++y) {
        float t0 = float(y) * PI / float(h);
        float t1 = float(y + 1u) * PI / float(h);
        float d_omega = (2.0 * PI / float(w)) * (cos(t0) - cos(t1));
        float v = (float(y) + 0.5) / float(h);
        for (uint x = bx * bs; x < x1; ++x) {
            vec3 l = uv_to_dir(vec2((float(x) + 0.5) / float(w), v));
            float c = dot(n, l);
            if (c > 0.0) {
                sum += texelFetch(env_map, ivec2(x, y), 0).rgb * (c * d_omega);
            }
        }
    }
    return sum;
}

vec3 integrate_irradiance(vec3 n) {
    uint bxs = pc.env.w, bys = pc.map.z;
    vec3 sum = vec3(0.0);
    for (uint by = 0u; by < bys; ++by) {
        for (uint bx = 0u; bx < bxs; ++bx) {
            Block b = blocks[by * bxs + bx];
            float c = dot(n, b.cone.xyz);
            // A small margin sends borderline blocks to the exact path.
            if (c >= b.cone.w + 1e-5) {
                sum += vec3(dot(n, b.d_r.xyz), dot(n, b.d_g.xyz), dot(n, b.d_b.xyz));
            } else if (c > -b.cone.w - 1e-5) {
                sum += integrate_block(n, bx, by);
            }
        }
    }
    return max(sum, vec3(0.0));
}
