// Extracted cap lights (`LightTable` in src/passes/cone_trace.rs), read by
// the cone tracer (one shadow cone each) and the resolve (their irradiance).
// The includer defines LIGHTS_BINDING.
#ifndef DIROCC_LIGHTS_GLSL
#define DIROCC_LIGHTS_GLSL

layout(std140, set = 0, binding = LIGHTS_BINDING) uniform Lights {
    vec4 light_dir[MAX_LIGHTS];      // unit direction to the centre; w: half-angle α
    vec4 light_radiance[MAX_LIGHTS]; // rgb; w: tan α
};

#endif
