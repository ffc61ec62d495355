// The host's G-buffer conventions (src/passes/gbuffer_conventions.rs packs
// them into a push block's `gbuffer` words): x holds the flags, y and z the
// normal's multiply and add as f32 bits.
#ifndef GBUFFER_CONVENTIONS_GLSL
#define GBUFFER_CONVENTIONS_GLSL

const uint GBUFFER_REVERSED_DEPTH = 1u;
const uint GBUFFER_OCTAHEDRAL = 2u;

// Whether a depth value is background: the far end of the range.
bool gbuffer_background(uvec4 c, float depth) {
    return (c.x & GBUFFER_REVERSED_DEPTH) != 0u ? depth <= 0.0 : depth >= 1.0;
}

// The depth of the far plane (or infinity): where a background pixel's ray
// is unprojected, as under forward depth, away from the near plane's
// cancellation.
float gbuffer_far_depth(uvec4 c) {
    return (c.x & GBUFFER_REVERSED_DEPTH) != 0u ? 0.0 : 1.0;
}

float gbuffer_sign(float v) { return v >= 0.0 ? 1.0 : -1.0; }

// The world normal of a texel. xyz: the mapped channels as they are (the
// default multiply 1, add 0 leaves the texel's bits, −0 included, so the
// default G-buffer is read as before); octahedral: decoded and normalized.
vec3 gbuffer_normal(uvec4 c, vec4 t) {
    float m = uintBitsToFloat(c.y), a = uintBitsToFloat(c.z);
    vec4 v = (m == 1.0 && a == 0.0) ? t : t * m + a;
    if ((c.x & GBUFFER_OCTAHEDRAL) == 0u) return v.xyz;
    vec2 e = v.xy;
    float z = 1.0 - abs(e.x) - abs(e.y);
    vec3 n = z >= 0.0 ? vec3(e, z)
                      : vec3((1.0 - abs(e.y)) * gbuffer_sign(e.x), (1.0 - abs(e.x)) * gbuffer_sign(e.y), z);
    return normalize(n);
}

#endif
