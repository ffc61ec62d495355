#version 460
// World position from depth and the inverse view-projection, for hosts whose
// G-buffer has no position target. xyz world, w = 1 on geometry, 0 on
// background (the far end of the depth range): the convention of the G-buffer's own position image.
// Costs ~1e-4 of the view distance in precision (see gbuffer.rs).
#include "trace_common.glsl"
#include "gbuffer_conventions.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0) uniform sampler2D depth_tex;
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D position;

layout(push_constant) uniform Push {
    mat4 inv_view_proj;
    uvec4 size;
    uvec4 gbuffer; // gbuffer_conventions.glsl
} pc;

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.size.x || p.y >= pc.size.y) return;
    float depth = texelFetch(depth_tex, ivec2(p), 0).r;
    vec4 value = vec4(0.0);
    if (!gbuffer_background(pc.gbuffer, depth)) {
        value = vec4(unproject(pc.inv_view_proj, vec2(p), vec2(pc.size.xy), depth), 1.0);
    }
    imageStore(position, ivec2(p), value);
}
