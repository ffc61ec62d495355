// What the cone tracer, the upsample and the resolve agree on: the camera
// ray of a pixel and how the visibility tiles are laid out. A trace sample
// is the world position of the G-buffer pixel `gbuffer_downsample` kept.
#ifndef DIROCC_TRACE_COMMON_GLSL
#define DIROCC_TRACE_COMMON_GLSL

// World position of full-resolution pixel `fp` at depth `depth` (pixel row 0
// is the top of the image: NDC y = +1, the flipped viewport).
// Pixel centre fp of a full-size image at `depth`, through an inverse
// projection, before the divide by w.
vec4 pixel_clip_point(mat4 inverse_matrix, vec2 fp, vec2 full, float depth) {
    vec2 ndc = vec2((fp.x + 0.5) / full.x * 2.0 - 1.0, 1.0 - (fp.y + 0.5) / full.y * 2.0);
    return inverse_matrix * vec4(ndc, depth, 1.0);
}

vec3 unproject(mat4 inv_view_proj, vec2 fp, vec2 full, float depth) {
    vec4 w = pixel_clip_point(inv_view_proj, fp, full, depth);
    return w.xyz / w.w;
}

// Visibility tiles, stacked vertically (tile k = rows [k·H, (k+1)·H)):
// tile 0 = (AO, bent normal xyz); then the values, 4 per texel: the N
// sector visibilities V_i (value i), then the L light visibilities (value
// N + l). The lights fill the sectors' last texel first, so N = 5 with up
// to 3 lights needs no tile of its own (src/occlusion/mod.rs mirrors this).
uint value_tiles(uint sectors, uint lights) { return (sectors + lights + 3u) / 4u; }
// Tile and channel of value j.
uvec2 value_slot(uint j) { return uvec2(1u + j / 4u, j % 4u); }

// MAX_CONES, MAX_SECTORS, MAX_LIGHTS, MAX_STEPS, the METHOD_* and VIEW_*
// codes and the env block sizes are defined by the compiler from src/shader_constants.rs.

#endif
