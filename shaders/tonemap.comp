#version 460
// HDR → display: exposure, a filmic curve (Narkowicz's ACES fit), sRGB encode.

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D hdr;
layout(set = 0, binding = 1, rgba8) uniform writeonly image2D display;

layout(push_constant) uniform Push {
    vec4 params; // x = exposure multiplier
    uvec4 size;
} pc;

// The fit reaches 1 at x = 7.24 and stays above it (towards 2.51/2.43), so
// x is capped at 1e4 first: the same output below the cap, and no x² that
// overflows f32 (past ~1.1e19 the ratio was inf/inf, a NaN the clamp made
// black where white is due; maps hold radiance up to 1e30).
vec3 aces(vec3 x) {
    x = min(x, vec3(1e4));
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}

vec3 srgb(vec3 c) {
    return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.size.x || p.y >= pc.size.y) return;
    vec3 c = imageLoad(hdr, ivec2(p)).rgb * pc.params.x;
    imageStore(display, ivec2(p), vec4(srgb(aces(max(c, vec3(0.0)))), 1.0));
}
