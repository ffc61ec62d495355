#version 460
// `specular_occlusion`: the visibility of a GGX lobe per pixel, from the
// full-resolution visibility tiles — the GLSL twin of
// src/occlusion/specular.rs (the formulas and the lattice are that file's;
// its header says what the two estimators assume). Writes (sectors, bent
// cone): the sector estimator and the bent-cone baseline.
#include "common.glsl"
#include "frame.glsl"
#include "trace_common.glsl"
#include "gbuffer_conventions.glsl"
#define CONES_BINDING 3
#include "cones.glsl"
#define LIGHTS_BINDING 4
#include "lights.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0) uniform sampler2D position_tex; // xyz world, w = 1 on geometry
layout(set = 0, binding = 1) uniform sampler2D normal_tex;   // the host's encoding
layout(set = 0, binding = 2) uniform sampler2D vis;          // full-resolution visibility tiles
layout(set = 0, binding = 5) uniform sampler2D roughness_tex; // r: perceptual roughness (or a 1x1 stand-in)
layout(set = 0, binding = 6, rg32f) uniform writeonly image2D occlusion;

layout(push_constant) uniform Push {
    uvec4 size;    // width, height, sectors N, lights L
    vec4 eye;      // xyz; w: the roughness of every pixel, or < 0: roughness_tex's r
    uvec4 set;     // cones K
    uvec4 gbuffer; // gbuffer_conventions.glsl
} pc;

const float MIN_ROUGHNESS = 0.02;
const float MIN_VIEW_COSINE = 1e-3;
const float INV_GOLDEN = 0.6180339887498949;

float lambda(float alpha, float c) {
    float c2 = max(c * c, 1e-12);
    float tan2 = max(1.0 - c2, 0.0) / c2;
    return 0.5 * (sqrt(1.0 + alpha * alpha * tan2) - 1.0);
}

float tile_value(ivec2 ip, uint j) {
    uvec2 slot = value_slot(j);
    return texelFetch(vis, ivec2(ip.x, ip.y + int(slot.x * pc.size.y)), 0)[slot.y];
}

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.size.x || p.y >= pc.size.y) return;
    ivec2 ip = ivec2(p);
    vec4 position = texelFetch(position_tex, ip, 0);
    if (position.w < 0.5) {
        imageStore(occlusion, ip, vec4(1.0, 1.0, 0.0, 0.0));
        return;
    }
    vec3 n = normalize(gbuffer_normal(pc.gbuffer, texelFetch(normal_tex, ip, 0)));
    vec3 t, b;
    tangent_frame(n, t, b);
    vec3 view = normalize(pc.eye.xyz - position.xyz);
    vec3 v = vec3(dot(t, view), dot(b, view), dot(n, view));
    if (v.z < MIN_VIEW_COSINE) {
        vec2 side = dot(v.xy, v.xy) > 0.0 ? normalize(v.xy) : vec2(1.0, 0.0);
        v = vec3(side * sqrt(1.0 - MIN_VIEW_COSINE * MIN_VIEW_COSINE), MIN_VIEW_COSINE);
    }
    float roughness = pc.eye.w >= 0.0 ? pc.eye.w : texelFetch(roughness_tex, ip, 0).r;
    float alpha = clamp(roughness, MIN_ROUGHNESS, 1.0);
    alpha *= alpha;
    vec4 ao_bent = texelFetch(vis, ip, 0);
    float cos_v = sqrt(1.0 - clamp(ao_bent.x, 0.0, 1.0));
    vec3 bent = dot(ao_bent.yzw, ao_bent.yzw) > 0.0 ? normalize(ao_bent.yzw) : n;
    vec3 vh = normalize(vec3(alpha * v.x, alpha * v.y, v.z));
    float lambda_v = lambda(alpha, v.z);
    float seen_sectors = 0.0, seen_cone = 0.0, all = 0.0;
    for (uint k = 0u; k < LOBE_SAMPLES; ++k) {
        vec2 u = vec2((float(k) + 0.5) / float(LOBE_SAMPLES), fract(float(k) * INV_GOLDEN));
        float phi = 2.0 * PI * u.x;
        float z = (1.0 - u.y) * (1.0 + vh.z) - vh.z;
        float sin_t = sqrt(clamp(1.0 - z * z, 0.0, 1.0));
        vec3 c = vec3(sin_t * cos(phi), sin_t * sin(phi), z) + vh;
        vec3 h = normalize(vec3(alpha * c.x, alpha * c.y, max(c.z, 0.0)));
        vec3 l = 2.0 * dot(v, h) * h - v;
        if (l.z <= 0.0) continue;
        float w = (1.0 + lambda_v) / (1.0 + lambda_v + lambda(alpha, l.z));
        vec3 lw = normalize(t * l.x + b * l.y + n * l.z);
        // The sector of l: its nearest cone's, in the local frame.
        uint best = 0u;
        float top = -2.0;
        for (uint j = 0u; j < MAX_CONES; ++j) {
            float d = dot(cones[j].axis.xyz, l);
            bool nearer = j < pc.set.x && d > top;
            best = nearer ? j : best;
            top = nearer ? d : top;
        }
        float value = tile_value(ip, cones[best].sector.x);
        // A light's cap holding l decides instead (the first).
        bool in_cap = false;
        for (uint i = 0u; i < MAX_LIGHTS; ++i) {
            bool hit = i < pc.size.w && !in_cap && dot(light_dir[i].xyz, lw) >= cos(light_dir[i].w);
            value = hit ? tile_value(ip, pc.size.z + i) : value;
            in_cap = in_cap || hit;
        }
        seen_sectors += w * value;
        seen_cone += dot(bent, lw) > cos_v ? w : 0.0;
        all += w;
    }
    vec2 so = all > 0.0 ? vec2(seen_sectors, seen_cone) / all : vec2(1.0);
    imageStore(occlusion, ip, vec4(so, 0.0, 0.0));
}
