// Conventions shared by every shader (DESIGN.md §3). The Rust side mirrors
// these in src/env (direction_to_uv / uv_to_direction).
#ifndef DIROCC_COMMON_GLSL
#define DIROCC_COMMON_GLSL

const float PI = 3.14159265358979323846;

// Equirectangular mapping: u = 0.5 + atan2(d.x, -d.z) / 2π, v = acos(d.y) / π.
// Row 0 is the top (+Y); the image centre is seen looking along −Z.
vec2 dir_to_uv(vec3 d) {
    float u = 0.5 + atan(d.x, -d.z) / (2.0 * PI);
    float v = acos(clamp(d.y, -1.0, 1.0)) / PI;
    return vec2(u, v);
}

vec3 uv_to_dir(vec2 uv) {
    float theta = uv.y * PI;
    float phi = (uv.x - 0.5) * 2.0 * PI;
    float s = sin(theta);
    return vec3(s * sin(phi), cos(theta), -s * cos(phi));
}

#endif
