#version 460
// `gbuffer_downsample`: position and normal at the trace resolution. Each trace
// pixel keeps the *nearest* of its factor×factor G-buffer pixels (smallest
// depth) — a foreground sample occludes what lies behind it, and a thin
// foreground feature that covers any pixel of a block keeps a trace sample,
// which the upsample's depth test can then match. The kept pixel's world
// position and normal are copied as they are (w = 1 on geometry, as in the
// G-buffer).
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0) uniform sampler2D depth_tex;
layout(set = 0, binding = 1) uniform sampler2D normal_tex;
layout(set = 0, binding = 2) uniform sampler2D position_tex;
layout(set = 0, binding = 3, rgba32f) uniform writeonly image2D out_position;
layout(set = 0, binding = 4, rgba16f) uniform writeonly image2D out_normal;

layout(push_constant) uniform Push {
    uvec4 size; // trace width, height; full width, height
    uvec4 factor;
} pc;

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.size.x || p.y >= pc.size.y) return;
    int f = int(pc.factor.x);
    float best = 2.0;
    ivec2 best_px = ivec2(p) * f;
    for (int i = 0; i < 16; ++i) {
        ivec2 s = ivec2(i % 4, i / 4);
        ivec2 q = ivec2(p) * f + s;
        if (s.x < f && s.y < f && q.x < int(pc.size.z) && q.y < int(pc.size.w)) {
            float d = texelFetch(depth_tex, q, 0).r;
            if (d < best) { best = d; best_px = q; }
        }
    }
    vec3 n = texelFetch(normal_tex, best_px, 0).xyz;
    vec4 position = texelFetch(position_tex, best_px, 0);
    imageStore(out_position, ivec2(p), best < 1.0 ? position : vec4(0.0));
    imageStore(out_normal, ivec2(p), best < 1.0 ? vec4(n, 1.0) : vec4(0.0, 1.0, 0.0, 0.0));
}
