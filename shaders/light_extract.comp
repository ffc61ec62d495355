#version 460
// light_extract: the residual environment's prefilter tables, on the GPU.
// The analysis (src/env/lights.rs) labels every texel with the light it
// belongs to, if any, and gives each light the surrounding level its texels
// are filled with. This pass applies that fill and rebuilds what the
// prefilters read: L·dω per texel, both levels of the block table and the
// row prefix sums. One invocation per block, coarse blocks first, then fine
// ones, then one per row. The fine blocks tile the map exactly once, so
// they also write the per-texel table. The block cones are geometry only
// and are copied from the source's table.
#include "env_tables.glsl"

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = 0) readonly buffer SourceBlocks { Block source_blocks[]; };
layout(std430, set = 0, binding = 1) readonly buffer Angles { vec4 angles[]; };
layout(std430, set = 0, binding = 2) readonly buffer SourceWeighted { vec4 source_weighted[]; };
// 0: the texel stays; i > 0: it belonged to light i − 1.
layout(std430, set = 0, binding = 3) readonly buffer Labels { uint labels[]; };
// Per light: the fill radiance (rgb).
layout(std430, set = 0, binding = 4) readonly buffer Fills { vec4 fills[]; };
layout(std430, set = 0, binding = 5) writeonly buffer Blocks { Block blocks[]; };
layout(std430, set = 0, binding = 6) writeonly buffer Weighted { vec4 weighted[]; };
layout(std430, set = 0, binding = 7) writeonly buffer RowsHigh { float rows_high[]; };
layout(std430, set = 0, binding = 8) writeonly buffer RowsLow { float rows_low[]; };

layout(push_constant) uniform Push {
    uvec4 env;   // width, height, coarse blocks x, coarse blocks y
    uvec4 fine;  // fine blocks x, fine blocks y
} pc;

// The residual's L dω of texel i (of row angles `row`).
vec3 residual(uint i, vec4 row) {
    uint label = labels[i];
    return label == 0u ? source_weighted[i].rgb : fills[label - 1u].rgb * row.z;
}

// hi + lo += v without losing v's low bits to hi's rounding (Knuth's
// two-sum), then renormalised so that hi is the f32 rounding of the sum,
// as the CPU's table stores it: a smooth row reads hi alone. `precise`
// keeps the compiler from simplifying the error terms to zero.
void accumulate(inout vec3 hi, inout vec3 lo, vec3 v) {
    precise vec3 sum = hi + v;
    precise vec3 v_part = sum - hi;
    precise vec3 error = (hi - (sum - v_part)) + (v - v_part) + lo;
    precise vec3 rounded = sum + error;
    lo = error - (rounded - sum);
    hi = rounded;
}

void store_high(uint at, vec3 v) {
    rows_high[at] = v.r;
    rows_high[at + 1u] = v.g;
    rows_high[at + 2u] = v.b;
}

void store_low(uint at, vec3 v) {
    rows_low[at] = v.r;
    rows_low[at + 1u] = v.g;
    rows_low[at + 2u] = v.b;
}

void store_entry(uint at, vec3 h1, vec3 hs, vec3 hc, vec3 l1, vec3 ls, vec3 lc) {
    store_high(at, h1);
    store_high(at + 3u, hs);
    store_high(at + 6u, hc);
    store_low(at, l1);
    store_low(at + 3u, ls);
    store_low(at + 6u, lc);
}

// Row y's prefix sums (env_tables.glsl), left to right in double-float, in
// one pass; entry 0 and its flag (the rule of `needs_low_parts` in
// src/passes/env_tables.rs) last, once the row's span is known.
void write_row(uint y) {
    uint w = pc.env.x, h = pc.env.y;
    vec4 row = angles[y];
    vec3 lowest = vec3(3.0e38), highest = vec3(0.0);
    vec3 h1 = vec3(0.0), hs = vec3(0.0), hc = vec3(0.0), l1 = vec3(0.0), ls = vec3(0.0), lc = vec3(0.0);
    for (uint x = 0u; x < w; ++x) {
        vec3 v = residual(y * w + x, row);
        lowest = min(lowest, v);
        highest = max(highest, v);
        vec2 col = angles[h + x].xy;
        accumulate(h1, l1, v);
        accumulate(hs, ls, v * col.x);
        accumulate(hc, lc, v * col.y);
        store_entry(row_entry(y, x + 1u, w), h1, hs, hc, l1, ls, lc);
    }
    float flag = any(greaterThan(highest, float(ROW_SPAN) * lowest)) ? 1.0 : 0.0;
    store_entry(row_entry(y, 0u, w), vec3(0.0), vec3(0.0), vec3(0.0), vec3(flag, 0.0, 0.0), vec3(0.0), vec3(0.0));
}

void main() {
    uint b = gl_GlobalInvocationID.x;
    uint coarse = pc.env.z * pc.env.w;
    uint blocks_end = coarse + pc.fine.x * pc.fine.y;
    if (b >= blocks_end) {
        if (b < blocks_end + pc.env.y) write_row(b - blocks_end);
        return;
    }
    bool is_fine = b >= coarse;
    uint side = is_fine ? FINE : COARSE;
    uint across = is_fine ? pc.fine.x : pc.env.z;
    uint index = is_fine ? b - coarse : b;
    uvec2 origin = uvec2(index % across, index / across) * side;
    uint w = pc.env.x, h = pc.env.y;
    vec3 d_r = vec3(0.0), d_g = vec3(0.0), d_b = vec3(0.0);
    for (uint y = origin.y; y < min(origin.y + side, h); ++y) {
        vec4 row = angles[y];
        for (uint x = origin.x; x < min(origin.x + side, w); ++x) {
            uint i = y * w + x;
            vec3 v = residual(i, row);
            if (is_fine) {
                weighted[i] = vec4(v, 0.0);
            }
            vec3 l = angle_dir(row, angles[h + x].xy);
            d_r += l * v.r;
            d_g += l * v.g;
            d_b += l * v.b;
        }
    }
    blocks[b] = Block(vec4(d_r, 0.0), vec4(d_g, 0.0), vec4(d_b, 0.0), source_blocks[b].cone);
}
