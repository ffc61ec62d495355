#version 460
// `gbuffer_downsample`: position and normal at the trace resolution. Each trace
// pixel keeps the *nearest* of its factor×factor G-buffer pixels — a
// foreground sample occludes what lies behind it, and a thin foreground
// feature that covers any pixel of a block keeps a trace sample, which the
// upsample's depth test can then match. Nearest by the distance of the
// pixel's world position from the eye, not by depth: forward depth keeps ~1e-7
// of its range near 1, so whole blocks of a far floor tie and the first pixel
// won, and reverse-Z (exact there) kept another; the distance is the same
// under every depth convention, which then decides only what is background.
// (Clip w, the planar depth, measured as well on the tuning set but follows
// the noise of positions reconstructed from depth; docs/accuracy/split.md.)
// The kept pixel's world position and normal are copied (w = 1 on geometry,
// as in the G-buffer); the normal is decoded from the host's encoding.
#include "gbuffer_conventions.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0) uniform sampler2D depth_tex;
layout(set = 0, binding = 1) uniform sampler2D normal_tex;
layout(set = 0, binding = 2) uniform sampler2D position_tex;
layout(set = 0, binding = 3, rgba32f) uniform writeonly image2D out_position;
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_normal;

layout(push_constant) uniform Push {
    uvec4 size; // trace width, height; full width, height
    uvec4 factor;
    uvec4 gbuffer; // gbuffer_conventions.glsl
    vec4 eye;      // xyz
} pc;

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.size.x || p.y >= pc.size.y) return;
    int f = int(pc.factor.x);
    // Squared distance from the eye of the kept pixel; the first of equals stays.
    float best = 0.0;
    ivec2 best_px = ivec2(-1);
    for (int i = 0; i < 16; ++i) {
        ivec2 s = ivec2(i % 4, i / 4);
        ivec2 q = ivec2(p) * f + s;
        if (s.x < f && s.y < f && q.x < int(pc.size.z) && q.y < int(pc.size.w)
            && !gbuffer_background(pc.gbuffer, texelFetch(depth_tex, q, 0).r)) {
            vec3 d = texelFetch(position_tex, q, 0).xyz - pc.eye.xyz;
            float d2 = dot(d, d);
            if (best_px.x < 0 || d2 < best) { best = d2; best_px = q; }
        }
    }
    bool geometry = best_px.x >= 0;
    best_px = max(best_px, ivec2(0));
    vec3 n = gbuffer_normal(pc.gbuffer, texelFetch(normal_tex, best_px, 0));
    vec4 position = texelFetch(position_tex, best_px, 0);
    imageStore(out_position, ivec2(p), geometry ? position : vec4(0.0));
    imageStore(out_normal, ivec2(p), geometry ? vec4(n, 1.0) : vec4(0.0, 1.0, 0.0, 0.0));
}
