// The resolve's body, shared by resolve.comp (RGBA32F) and its variants for
// other output formats (resolve_rgba16f.comp, resolve_b10g11r11.comp).
// Shading: radiance = albedo/π · E on geometry, the environment behind it.
// E by method (design.md §3, issue "directional occlusion end to end"):
//   none         E(n)
//   ao           E(n) · AO
//   bent-normal  E(bent) · AO
//   multi        Σ_i V_i E_i(n) + Σ_l V_l E_l(n)   (sector maps + cap lights)
// The baselines read the classic map of the original environment; multi
// reads the sector maps of the environment with its lights cut out.
#define LIGHTS_BINDING 6
#include "common.glsl"
#include "lights.glsl"
#include "trace_common.glsl"
#include "gbuffer_conventions.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
#include "dispatch_order.glsl"
layout(set = 0, binding = 0) uniform sampler2D depth_tex;
layout(set = 0, binding = 1) uniform sampler2D normal_tex;
layout(set = 0, binding = 2) uniform sampler2D albedo_tex;
layout(set = 0, binding = 3) uniform sampler2D irradiance_maps; // classic map, or N stacked sector maps
layout(set = 0, binding = 4) uniform sampler2D env_map;
// The output image's format: the including file defines RESOLVE_OUTPUT_FORMAT
// (one shader per format a host may ask for, OutputFormat in passes/resolve.rs).
layout(set = 0, binding = 7, RESOLVE_OUTPUT_FORMAT) uniform writeonly image2D hdr;
layout(set = 0, binding = 5) uniform sampler2D vis; // full-resolution visibility tiles

layout(push_constant) uniform Push {
    mat4 ray_direction; // clip -> ray direction from the origin, in the map's frame (resolve.rs ray_into_map)
    uvec4 size;   // width, height, output quantity (0 radiance, 1 irradiance), method
    uvec4 set;    // map tiles N, lights L, debug view, debug index
    uvec4 order;  // x: row stride (dispatch_order.glsl)
    uvec4 gbuffer; // gbuffer_conventions.glsl
} pc;


// ∫_cap max(n·l, 0) dl for a cap of half-angle α at angle θ from n, horizon
// clipped — the GLSL twin of env::lights::cap_irradiance.
float cap_irradiance(float cos_theta, float alpha) {
    cos_theta = clamp(cos_theta, -1.0, 1.0);
    float sin_a = sin(alpha);
    float sin2 = sin_a * sin_a;
    float theta = acos(cos_theta);
    if (theta <= 0.5 * PI - alpha) return PI * sin2 * cos_theta;
    if (theta >= 0.5 * PI + alpha) return 0.0;
    float sin_theta = sqrt(max(1.0 - cos_theta * cos_theta, 0.0));
    float x = sqrt(max(1.0 / sin2 - 1.0, 0.0));
    float y = clamp(-x * cos_theta / max(sin_theta, 1e-30), -1.0, 1.0);
    float s = sin_theta * sqrt(max(1.0 - y * y, 0.0));
    return max(sin2 * (cos_theta * acos(y) - x * s) + atan(s, x), 0.0);
}

float tile_value(ivec2 ip, uint j) {
    uvec2 slot = value_slot(j);
    return texelFetch(vis, ivec2(ip.x, ip.y + int(slot.x * pc.size.y)), 0)[slot.y];
}

void main() {
    uvec2 p = scattered_invocation(pc.order.x);
    if (p.x >= pc.size.x || p.y >= pc.size.y) return;
    ivec2 ip = ivec2(p);
    float depth = texelFetch(depth_tex, ip, 0).r;
    if (gbuffer_background(pc.gbuffer, depth)) {
        // w > 0 at the far plane only scales the point: the direction is
        // xyz's (w = 0 there under an infinite reversed projection).
        float far = gbuffer_far_depth(pc.gbuffer);
        vec3 sky = sample_latlong(env_map, normalize(pixel_clip_point(pc.ray_direction, vec2(p), vec2(pc.size.xy), far).xyz));
        imageStore(hdr, ip, vec4(pc.set.z == VIEW_SHADED ? sky : vec3(0.0), 0.0));
        return;
    }
    vec3 n = normalize(gbuffer_normal(pc.gbuffer, texelFetch(normal_tex, ip, 0)));
    uint method = pc.size.w, maps = pc.set.x, lights = pc.set.y;
    vec4 ao_bent = method == METHOD_NONE ? vec4(1.0, n) : texelFetch(vis, ip, 0);
    vec3 e = vec3(0.0);
    vec3 light_e = vec3(0.0);
    float light_unoccluded = 0.0, light_visible = 0.0;
    if (method == METHOD_MULTI) {
        // Loops to the counts, not to MAX_SECTORS and MAX_LIGHTS with a test
        // inside: llvmpipe runs a body its lanes all skip (the resolve took
        // 1.2× as long under multi N = 5 with one light).
        for (uint i = 0u; i < maps; ++i) {
            e += tile_value(ip, i) * sample_prefiltered_tile(irradiance_maps, n, i, maps);
        }
        for (uint l = 0u; l < lights; ++l) {
            float el = cap_irradiance(dot(n, light_dir[l].xyz), light_dir[l].w);
            float v = tile_value(ip, maps + l);
            light_e += v * el * light_radiance[l].rgb;
            light_unoccluded += el;
            light_visible += v * el;
        }
        e += light_e;
    } else {
        vec3 lookup = method == METHOD_BENT ? ao_bent.yzw : n;
        e = sample_prefiltered(irradiance_maps, lookup) * ao_bent.x;
    }
    vec3 value;
    uint view = pc.set.z;
    if (view == VIEW_AO) {
        value = vec3(ao_bent.x);
    } else if (view == VIEW_SECTOR) {
        value = vec3(tile_value(ip, pc.set.w));
    } else if (view == VIEW_BENT) {
        value = ao_bent.yzw * 0.5 + 0.5;
    } else if (view == VIEW_LIGHTS) {
        // Shadow mask: the lit share of the lights' unoccluded irradiance.
        value = vec3(light_unoccluded > 0.0 ? light_visible / light_unoccluded : 0.0);
    } else {
        // Only radiance reads the albedo: a host without one binds a 1×1 stand-in.
        value = pc.size.z == 1u ? e / PI : texelFetch(albedo_tex, ip, 0).rgb / PI * e;
    }
    imageStore(hdr, ip, vec4(value, 1.0));
}
