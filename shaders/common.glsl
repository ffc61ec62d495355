// Conventions shared by every shader (design.md §3). The Rust side mirrors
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

// A lat-long environment read along d: bilinear, wrapping in u, clamped in
// v (the sampler `SamplerKind::LatLong`).
vec3 sample_latlong(sampler2D map, vec3 d) {
    return textureLod(map, dir_to_uv(d), 0.0).rgb;
}

// Prefiltered (irradiance) maps put their first and last rows exactly on
// the poles, θ_j = j·π/(H−1), so ±Y normals read a texel centre instead of
// a clamped row 0.7° away, and every other normal interpolates between two
// rows that bracket it.
vec3 prefiltered_dir(uvec2 texel, uvec2 size) {
    vec3 d = uv_to_dir(vec2((float(texel.x) + 0.5) / float(size.x), float(texel.y) / float(size.y - 1u)));
    // The pole rows are exactly ±Y: sin(π) rounds to 1e-7, and at −Y the
    // tangent frame turns with the direction of approach, so every texel of
    // the row would get a different frame. Exact −Y takes the fixed one.
    bool pole = texel.y == 0u || texel.y == size.y - 1u;
    return pole ? vec3(0.0, texel.y == 0u ? 1.0 : -1.0, 0.0) : d;
}

// The one way the resolve (and the probes) read a prefiltered map.
vec3 sample_prefiltered(sampler2D map, vec3 n) {
    vec2 size = vec2(textureSize(map, 0));
    vec2 uv = dir_to_uv(n);
    uv.y = (uv.y * (size.y - 1.0) + 0.5) / size.y;
    return textureLod(map, uv, 0.0).rgb;
}

// Tile `tile` of `tiles` prefiltered maps stacked vertically in one image
// (the sector maps): the same lookup, rows offset into the tile.
vec3 sample_prefiltered_tile(sampler2D map, vec3 n, uint tile, uint tiles) {
    vec2 size = vec2(textureSize(map, 0));
    float h = size.y / float(tiles);
    vec2 uv = dir_to_uv(n);
    uv.y = (float(tile) * h + uv.y * (h - 1.0) + 0.5) / size.y;
    return textureLod(map, uv, 0.0).rgb;
}

#endif
