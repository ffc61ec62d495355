#version 460
// `upsample`: the visibility tiles from the trace resolution to full
// resolution. Each full pixel blends the 2×2 trace samples around it with
// bilinear × depth × normal weights: depth similarity is the distance of the
// sample's position from this pixel's tangent plane, relative to the view
// distance (so it is scale-free and follows slanted floors); normal
// similarity is max(n·n', 0)^8. Background samples get no weight. When every
// weight vanishes (silhouettes, features thinner than a trace pixel) the
// sample nearest in depth is taken as it is — no division by zero. The 2×2
// always holds the pixel's own block, whose kept sample is the nearest of
// the block, so a geometry pixel always has a geometry sample to fall back to.
#include "gbuffer_conventions.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0) uniform sampler2D position_tex;     // full resolution; w = 1 on geometry
layout(set = 0, binding = 1) uniform sampler2D normal_tex;       // full resolution, the host's encoding
layout(set = 0, binding = 2) uniform sampler2D low_position_tex; // trace resolution
layout(set = 0, binding = 3) uniform sampler2D low_normal_tex;   // trace resolution
layout(set = 0, binding = 4) uniform sampler2D low_vis;        // trace tiles
layout(set = 0, binding = 5, rgba16_snorm) uniform writeonly image2D vis;

layout(push_constant) uniform Push {
    vec4 eye;     // xyz; w: depth sigma (relative plane distance)
    uvec4 size;   // trace width, height; full width, height
    uvec4 set;    // tiles, factor
    uvec4 gbuffer; // gbuffer_conventions.glsl
} pc;

void main() {
    uvec2 q = gl_GlobalInvocationID.xy;
    uint fw = pc.size.z, fh = pc.size.w, lw = pc.size.x, lh = pc.size.y;
    if (q.x >= fw || q.y >= fh) return;
    uint tiles = pc.set.x, f = pc.set.y;
    vec4 position = texelFetch(position_tex, ivec2(q), 0);
    if (position.w < 0.5) {
        // Background: the resolve draws the environment here.
        for (uint k = 0u; k < tiles; ++k) imageStore(vis, ivec2(q.x, q.y + k * fh), vec4(1.0));
        return;
    }
    vec3 n = normalize(gbuffer_normal(pc.gbuffer, texelFetch(normal_tex, ivec2(q), 0)));
    vec3 pos = position.xyz;
    float dist = max(distance(pos, pc.eye.xyz), 1e-30);
    vec2 u = (vec2(q) + 0.5) / float(f) - 0.5;
    ivec2 i0 = ivec2(floor(u));
    vec2 a = u - vec2(i0);
    float weights[4];
    ivec2 taps[4];
    float sum = 0.0;
    int nearest = -1;
    float nearest_gap = 1e30;
    for (int k = 0; k < 4; ++k) {
        ivec2 o = ivec2(k & 1, k >> 1);
        ivec2 s = clamp(i0 + o, ivec2(0), ivec2(lw - 1u, lh - 1u));
        taps[k] = s;
        weights[k] = 0.0;
        vec4 sample_pos = texelFetch(low_position_tex, s, 0);
        if (sample_pos.w > 0.5) {
            vec4 sn = texelFetch(low_normal_tex, s, 0);
            vec3 sp = sample_pos.xyz;
            float plane = abs(dot(sp - pos, n)) / (dist * pc.eye.w);
            float gap = abs(distance(sp, pc.eye.xyz) - dist);
            if (gap < nearest_gap) { nearest_gap = gap; nearest = k; }
            float bil = (o.x == 1 ? a.x : 1.0 - a.x) * (o.y == 1 ? a.y : 1.0 - a.y);
            float wn = pow(max(dot(normalize(sn.xyz), n), 0.0), 8.0);
            weights[k] = bil * exp(-plane * plane) * wn;
            sum += weights[k];
        }
    }
    // Where every weight vanished, the nearest sample alone (one-hot
    // weights): one blend for every tile, without a branch per tile.
    bool blend = sum > 1e-6;
    for (int t = 0; t < 4; ++t) weights[t] = blend ? weights[t] / sum : (t == nearest ? 1.0 : 0.0);
    for (uint k = 0u; k < tiles; ++k) {
        vec4 v = vec4(0.0);
        for (int t = 0; t < 4; ++t) {
            v += weights[t] * texelFetch(low_vis, ivec2(taps[t].x, taps[t].y + int(k * lh)), 0);
        }
        // No geometry sample at all: unreachable for a geometry pixel (see
        // above); unoccluded, not NaN.
        if (!blend && nearest < 0) v = k == 0u ? vec4(1.0, n) : vec4(1.0);
        if (k == 0u) {
            // A blend of bent normals is not unit length.
            float l = length(v.yzw);
            v.yzw = l > 1e-6 ? v.yzw / l : n;
        }
        imageStore(vis, ivec2(q.x, q.y + k * fh), v);
    }
}
