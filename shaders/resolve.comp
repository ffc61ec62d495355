#version 460
// Shading: radiance = albedo/π · E(n) on geometry, the environment behind it.
#include "common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0) uniform sampler2D depth_tex;
layout(set = 0, binding = 1) uniform sampler2D normal_tex;
layout(set = 0, binding = 2) uniform sampler2D albedo_tex;
layout(set = 0, binding = 3) uniform sampler2D irradiance_map;
layout(set = 0, binding = 4) uniform sampler2D env_map;
layout(set = 0, binding = 5, rgba32f) uniform writeonly image2D hdr;

layout(push_constant) uniform Push {
    mat4 inv_view_proj;
    vec4 eye;
    uvec4 size; // width, height, output quantity (0 radiance, 1 irradiance)
} pc;

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.size.x || p.y >= pc.size.y) return;
    ivec2 ip = ivec2(p);
    float depth = texelFetch(depth_tex, ip, 0).r;
    if (depth >= 1.0) {
        // Pixel row 0 is the top of the image: NDC y = +1 (flipped viewport).
        vec2 ndc = vec2((float(p.x) + 0.5) / float(pc.size.x) * 2.0 - 1.0,
                        1.0 - (float(p.y) + 0.5) / float(pc.size.y) * 2.0);
        vec4 far_point = pc.inv_view_proj * vec4(ndc, 1.0, 1.0);
        vec3 dir = normalize(far_point.xyz / far_point.w - pc.eye.xyz);
        vec3 sky = sample_latlong(env_map, dir);
        imageStore(hdr, ip, vec4(sky, 0.0));
        return;
    }
    vec3 n = normalize(texelFetch(normal_tex, ip, 0).xyz);
    vec3 e = sample_prefiltered(irradiance_map, n);
    vec3 albedo = texelFetch(albedo_tex, ip, 0).rgb;
    vec3 value = pc.size.z == 1u ? e / PI : albedo / PI * e;
    imageStore(hdr, ip, vec4(value, 1.0));
}
