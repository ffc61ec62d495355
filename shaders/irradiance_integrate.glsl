// E(n) = Σ_texels L(l) max(n·l, 0) dω over the env texel centres, exactly
// the sum the f64 reference computes, accelerated by a two-level block table
// built on the CPU (src/passes/env_irradiance.rs; light_extract.comp writes a
// residual's on the GPU): for a block of texels that
// lies wholly above n's horizon the sum is linear in n, Σ L dω (n·l) = n·D,
// so one dot product replaces the block; wholly below contributes 0; only
// blocks that straddle the horizon are refined, down to single texels.
#include "common.glsl"
#include "env_tables.glsl"

layout(std430, set = 0, binding = 0) readonly buffer Blocks { Block blocks[]; };
// Texel-centre angles, tabulated in f64 on the CPU: rows[y] = (cos θ, sin θ,
// dω of the row, 0), then cols[x] = (sin φ, cos φ, 0, 0) at offset height.
// Direction = (sin θ sin φ, cos θ, −sin θ cos φ), as uv_to_dir.
layout(std430, set = 0, binding = 1) readonly buffer Angles { vec4 angles[]; };
// L · dω per texel, row-major: a plain load is much cheaper than a texel
// fetch on software rasterizers, and the solid angle is folded in once.
layout(std430, set = 0, binding = 2) readonly buffer Weighted { vec4 weighted[]; };

#include "env_push.glsl"

// -1: wholly below the horizon of n, 1: wholly above, 0: straddles.
int side(vec3 n, vec4 cone) {
    float c = dot(n, cone.xyz);
    // A small margin sends borderline blocks down a level, to the exact path.
    if (c >= cone.w + 1e-5) return 1;
    if (c <= -cone.w - 1e-5) return -1;
    return 0;
}

vec3 block_sum(vec3 n, Block b) {
    return vec3(dot(n, b.d_r.xyz), dot(n, b.d_g.xyz), dot(n, b.d_b.xyz));
}

vec3 texel_sum(vec3 n, uint fx, uint fy) {
    uint w = pc.env.x, h = pc.env.y;
    vec3 sum = vec3(0.0);
    uint y1 = min((fy + 1u) * FINE, h);
    uint x1 = min((fx + 1u) * FINE, w);
    for (uint y = fy * FINE; y < y1; ++y) {
        vec4 row = angles[y];
        for (uint x = fx * FINE; x < x1; ++x) {
            vec3 l = angle_dir(row, angles[h + x].xy);
            float c = dot(n, l);
            if (c > 0.0) {
                sum += weighted[y * w + x].rgb * c;
            }
        }
    }
    return sum;
}

vec3 integrate_irradiance(vec3 n) {
    uint cxs = pc.env.z, cys = pc.env.w, fxs = pc.map.z;
    uint fys = (pc.env.y + FINE - 1u) / FINE;
    uint fine_base = cxs * cys;
    const uint R = COARSE / FINE;
    vec3 sum = vec3(0.0);
    for (uint cy = 0u; cy < cys; ++cy) {
        for (uint cx = 0u; cx < cxs; ++cx) {
            Block b = blocks[cy * cxs + cx];
            int s = side(n, b.cone);
            if (s > 0) {
                sum += block_sum(n, b);
            } else if (s == 0) {
                for (uint fy = cy * R; fy < min(cy * R + R, fys); ++fy) {
                    for (uint fx = cx * R; fx < min(cx * R + R, fxs); ++fx) {
                        Block f = blocks[fine_base + fy * fxs + fx];
                        int t = side(n, f.cone);
                        if (t > 0) {
                            sum += block_sum(n, f);
                        } else if (t == 0) {
                            sum += texel_sum(n, fx, fy);
                        }
                    }
                }
            }
        }
    }
    return max(sum, vec3(0.0));
}
