// `cone_trace` (included by the four cone_trace*.comp, which set
// ANISOTROPIC and EXACT_FILTER to 0 or 1): per trace pixel, the K cones of
// the layout through the voxel mip pyramid, one shadow cone per extracted
// light, written as visibility tiles (trace_common.glsl). The CPU twin is src/occlusion/twin.rs:
// any change here changes it too.
//
// A cone with half-angle α starts at the surface point lifted along n and
// samples at distance t (voxels) with footprint c = 2 t tan α: the mip level
// is log2(c), the step is Δ = `step`·c, and each sample's coverage a becomes
// an opacity for that step, then accumulates front to back. Two models:
//   coverage (σ = 0):  1 − (1 − a)^step — a is the opacity of a path of
//                      length c (the classic correction);
//   density (σ > 0):   1 − exp(−σ·a·Δ) — a is the occupied fraction, so a
//                      one-voxel wall keeps its optical depth σ at every mip
//                      level instead of fading as 2^−level (thin walls do
//                      not leak through coarse samples).
// The anisotropic pyramid (ANISOTROPIC = 1, src/voxel/directional.rs;
// level 0 from the voxelizer's face coverage, src/voxel/coverage.rs) keeps
// an extinction μ per level-0 voxel along each axis, every level in the
// `directional` image; a sample weights the three by |d|, the rate at
// which a ray along d crosses sheets facing each axis (a sheet keeps its
// depth at every angle), and blends levels like coverage:
//   anisotropic:       1 − exp(−μ·Δ).
// It stops when the accumulated opacity reaches `opaque` or the sample
// leaves the grid (the environment is at infinity: no distance falloff).
//
// Self-occlusion guard: the voxels a surface itself fills have their
// centres within ½‖n‖₁ of its tangent plane (+ a margin for interpolated
// normals). A trilinear sample on a level of cell size s reads level-0 voxel
// centres less than (1.5s − ½)‖n‖₁ below its own centre along n, and a
// footprint c between levels blends in the coarser one (s < 2c), so c is
// capped at (h − margin) / (3‖n‖₁) at height h; c = 1 reads level 0 alone,
// and the start is lifted to h = 1.5‖n‖₁ + margin, where it clears: flat and convex
// surfaces do not occlude themselves (V = 1 under an open sky, which the
// furnace test checks), at the price of finer (more) samples for cones near
// the horizon and no contact occlusion closer than the lift. A held sample
// is narrower than its cone, so it steps by the guard step (`guard_step`,
// default 1 footprint against `step`'s 0.5) once held to half its cone's
// footprint: consecutive samples still touch along the axis, and the
// grazing ring, 71 % of the samples at the plain step, takes fewer
// (docs/cone_costs.md).
//
// Light cones jump empty space (`distance_exit`, over the distances of
// `empty_distance`): narrow (a sun is ~0.5°), they would otherwise march
// level 0 in half-voxel steps to the grid's exit. Only samples that read
// nothing but empty voxels are skipped, so what changes is where the
// samples after a jump fall (docs/cone_costs.md).
// They also stop once past the box of occupied voxels for good
// (`leaves_occupied`, the box from `occupied_box`): every later sample
// would read zeros, so the visibility is the same, bit for bit.
// The hemisphere cones do not jump: they reach coarse levels within a few
// samples, where a sample's reach (1.5 cells of its coarser level) outgrows
// any empty cube around it, and llvmpipe runs both sides of a branch, so
// the test would cost every sample whether it jumps or not.
#define CONES_BINDING 4
#define LIGHTS_BINDING 5
#include "frame.glsl"
#include "cones.glsl"
#include "lights.glsl"
#include "trace_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
#include "dispatch_order.glsl"
layout(set = 0, binding = 0) uniform sampler2D position_tex; // xyz world, w = 1 on geometry
layout(set = 0, binding = 1) uniform sampler2D normal_tex;
layout(set = 0, binding = 2) uniform sampler3D voxels;      // level 0; isotropic: every level
layout(set = 0, binding = 3) uniform sampler3D directional; // anisotropic: levels 0.. (RGB = μ along x, y, z)
// occupied_box.glsl: the box of the occupied voxels, low and high corners.
layout(set = 0, binding = 6, rgba32f) uniform readonly image2D occupied_box;
layout(set = 0, binding = 7, rgba16_snorm) uniform writeonly image2D vis;
// empty_distance.glsl: per cell of level DISTANCE_LEVEL, the L∞ distance in
// cells to the nearest occupied one (capped).
layout(set = 0, binding = 8, r8ui) uniform readonly uimage3D empty_distance;

layout(push_constant) uniform Push {
    vec4 grid;    // origin xyz, voxel size (level 0)
    uvec4 size;   // trace width, height
    uvec4 set;    // cones K, sectors N, lights L
    vec4 params;  // step (× footprint), opaque threshold, guard margin (voxels), density σ (0: coverage)
    uvec4 mode;   // x: row stride (dispatch_order.glsl);
                  // y: unused;
                  // z: f32 bits of the guard step (× footprint of a guard-held sample)
} pc;

// Loops run to constant bounds (MAX_CONES, MAX_STEPS: src/shader_constants.rs). 4096
// steps of at least half a voxel cross the diagonal of a 512³ grid.

// The grid's resolution and top mip level, queried once per invocation in
// main (not per sample).
float grid_res;
float top_level;
// Every occupied level-0 voxel lies in [occupied_lo, occupied_hi] (voxel
// units; an empty grid gives an inverted box).
vec3 occupied_lo;
vec3 occupied_hi;

// Trilinear filtering as the Vulkan spec defines it for a LINEAR/LINEAR,
// clamp-to-edge sampler, with float weights from texel fetches: the same
// numbers as the f64 reference, where hardware filters quantize the weights
// (8 fractional bits on common GPUs and on llvmpipe for 8-bit texels).
// `x` is in units of the image's level-0 texels; `r0` is that level's size.
vec4 bilinear_level(sampler3D image, int r0, int level, vec3 x) {
    vec3 u = x / exp2(float(level)) - 0.5;
    vec3 i0 = floor(u);
    vec3 a = u - i0;
    ivec3 base = ivec3(i0);
    // Not textureSize(image, level): llvmpipe (Mesa 22.3) answers it for one
    // lane's level when the level differs across lanes.
    int r = max(r0 >> level, 1);
    vec4 sum = vec4(0.0);
    for (int k = 0; k < 8; ++k) {
        ivec3 o = ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1);
        vec3 w3 = mix(1.0 - a, a, vec3(o));
        ivec3 c = clamp(base + o, ivec3(0), ivec3(r - 1));
        sum += w3.x * w3.y * w3.z * texelFetch(image, c, level);
    }
    return sum;
}

// The filter is a compile-time choice (EXACT_FILTER) like the pyramid:
// llvmpipe runs both sides of a branch, a uniform one too, so with a branch
// on a push constant every hardware-filtered sample also paid for the
// exact filter's 8 or 16 texel fetches (cone_trace took 3× as long
// isotropic and 4.7× anisotropic; docs/cone_costs.md, "One filter per
// shader").
#if EXACT_FILTER
float sample_voxels(vec3 x, float lod) {
    lod = clamp(lod, 0.0, top_level);
    float lo = floor(lod);
    float d = lod - lo;
    float a = bilinear_level(voxels, int(grid_res), int(lo), x).r;
    return d > 0.0 ? mix(a, bilinear_level(voxels, int(grid_res), int(min(lo + 1.0, top_level)), x).r, d) : a;
}
#else
float sample_voxels(vec3 x, float lod) {
    return textureLod(voxels, x / grid_res, lod).r;
}
#endif

#if ANISOTROPIC
// Anisotropic: the extinction seen along a direction with absolute
// components w; the directional image's mip k is level k.
#if EXACT_FILTER
float directional_level(int level, vec3 x, vec3 w) {
    return dot(w, bilinear_level(directional, int(grid_res), level, x).rgb);
}

float sample_directional(vec3 x, float lod, vec3 w) {
    lod = clamp(lod, 0.0, top_level);
    float lo = floor(lod);
    float d = lod - lo;
    float a = directional_level(int(lo), x, w);
    return d > 0.0 ? mix(a, directional_level(int(min(lo + 1.0, top_level)), x, w), d) : a;
}
#else
float sample_directional(vec3 x, float lod, vec3 w) {
    return dot(w, textureLod(directional, x / grid_res, clamp(lod, 0.0, top_level)).rgb);
}
#endif
#endif

// A sample of footprint c reads level-0 voxels within this many times
// 2^⌈log2 c⌉ of x: 1.5 cells of the coarser of the two trilinear levels
// it blends (their 2×2×2 texels), plus 1/128 for the texture unit's
// fixed-point coordinates (src/occlusion/twin.rs: `READ_REACH`). The
// jump and the stop below both rest on it.
const float READ_REACH = 1.5 * (1.0 + 1.0 / 128.0);

// The distance along `dir` that a light cone may jump from `x` (0: none).
// A sample of footprint c reads level-0 voxels within reach =
// READ_REACH·2^⌈log2 c⌉ of x. The distance image says that every cell of
// level DISTANCE_LEVEL within D − 1 cells of x's cell (L∞) is empty: if x
// lies in that cube shrunk by reach, every later sample whose reach stays
// inside it reads zero, and the cone may move to where x leaves the shrunk
// cube. Cells past the grid's edge count as empty: a sample there reads
// the edge's texels, which lie within its reach.
float distance_exit(vec3 x, vec3 dir, float c) {
    float cell = exp2(float(DISTANCE_LEVEL));
    float reach = READ_REACH * exp2(ceil(log2(c)));
    int r = max(int(grid_res) >> DISTANCE_LEVEL, 1);
    ivec3 k = clamp(ivec3(floor(x / cell)), ivec3(0), ivec3(r - 1));
    float d = float(imageLoad(empty_distance, k).r);
    vec3 lo = (vec3(k) - (d - 1.0)) * cell + reach;
    vec3 hi = (vec3(k) + d) * cell - reach;
    if (d == 0.0 || any(lessThan(x, lo)) || any(greaterThan(x, hi))) return 0.0;
    vec3 face = mix(x - lo, hi - x, greaterThanEqual(dir, vec3(0.0))) / max(abs(dir), vec3(1e-12));
    return max(min(face.x, min(face.y, face.z)), 0.0);
}

// The opacity of a step of step_factor·c voxels whose sample (footprint
// c) read `s`. The pyramid is a compile-time choice: a branch on it inside
// the marching loop made the isotropic tracer 3× slower on llvmpipe.
float step_opacity(float s, float step_factor, float c) {
#if ANISOTROPIC
    return 1.0 - exp(-max(s, 0.0) * step_factor * c);
#else
    float a = clamp(s, 0.0, 1.0);
    return pc.params.w > 0.0 ? 1.0 - exp(-pc.params.w * a * step_factor * c) : 1.0 - pow(1.0 - a, step_factor);
#endif
}

// A sample of footprint 1 (mip level 0 alone): what sample_directional and
// sample_voxels return at lod 0, without the coarser level they also fetch
// there with weight 0.
float level0_sample(vec3 x, vec3 w) {
#if ANISOTROPIC
#if EXACT_FILTER
    return dot(w, bilinear_level(directional, int(grid_res), 0, x).rgb);
#else
    return dot(w, textureLod(directional, x / grid_res, 0.0).rgb);
#endif
#else
#if EXACT_FILTER
    return bilinear_level(voxels, int(grid_res), 0, x).r;
#else
    return textureLod(voxels, x / grid_res, 0.0).r;
#endif
#endif
}

// Accumulates a step's opacity and advances t; false once opaque.
bool accumulate(float a, float advance, inout float t, inout float occ) {
    occ += (1.0 - occ) * a;
    if (occ >= pc.params.y) return false;
    t += advance;
    return true;
}

bool inside_grid(vec3 x) {
    return !(any(lessThan(x, vec3(0.0))) || any(greaterThan(x, vec3(grid_res))));
}

// The cone's own footprint at t, and the footprint c its sample takes
// there: at least one voxel, held by the self-occlusion guard at height
// lift + t·dn.
float own_footprint(float t, float tan_half) {
    return 2.0 * t * tan_half;
}
float footprint(float t, float tan_half, float dn, float lift, float l1) {
    return max(1.0, min(own_footprint(t, tan_half), (lift + t * dn - pc.params.z) / (3.0 * l1)));
}

// One step of a cone: samples at t, accumulates into occ and advances t.
// False once the cone is done (left the grid or opaque).
bool cone_step(vec3 start, vec3 dir, float tan_half, float dn, float lift, float l1, inout float t, inout float occ) {
    vec3 x = start + dir * t;
    if (!inside_grid(x)) return false;
    float own = own_footprint(t, tan_half);
    float c = footprint(t, tan_half, dn, lift, l1);
    // A sample the guard holds to half its cone's footprint or less steps
    // by the guard step; between half and all of it, by a blend (no jump
    // in the step where f32 and the f64 twin could disagree on a side).
    float step_factor = mix(uintBitsToFloat(pc.mode.z), pc.params.x, clamp(2.0 * c / own - 1.0, 0.0, 1.0));
#if ANISOTROPIC
    float s = sample_directional(x, log2(c), abs(dir));
#else
    float s = sample_voxels(x, log2(c));
#endif
    return accumulate(step_opacity(s, step_factor, c), step_factor * c, t, occ);
}

// cone_step where the cone's own footprint 2t·tan α is at most one voxel:
// there c = 1 whatever the guard (c = max(1, min(own, ·))) and the step is
// the plain one (2c/own − 1 ≥ 1), so the sample reads level 0 alone.
bool fine_step(vec3 start, vec3 dir, vec3 w, inout float t, inout float occ) {
    vec3 x = start + dir * t;
    if (!inside_grid(x)) return false;
    return accumulate(step_opacity(level0_sample(x, w), pc.params.x, 1.0), pc.params.x, t, occ);
}

float trace_cone(vec3 start, vec3 dir, float tan_half, float dn, float lift, float l1) {
    float occ = 0.0;
    float t = 1.0;
    for (uint i = 0u; i < MAX_STEPS; ++i) {
        if (!cone_step(start, dir, tan_half, dn, lift, l1, t, occ)) break;
    }
    return 1.0 - occ;
}

// Whether every later sample of a light cone at t (position x) reads only
// voxels outside the occupied box, so that it can stop with the opacity it
// has: a sample of footprint c reads voxels within READ_REACH·2^⌈log2 c⌉ ≤
// 3.03c of x, and c ≤ max(1, 2t tan α) ≤ 1 + 2t tan α. Past the box on axis
// k by more than that reach, and moving away along k at |d_k| ≥ 2·3.03 tan
// α, the gap grows at least as fast as the reach, for every later sample.
bool leaves_occupied(vec3 x, vec3 dir, float t, float tan_half) {
    const float REACH = 2.0 * READ_REACH;
    float reach = REACH * (1.0 + own_footprint(t, tan_half));
    vec3 gap = mix(occupied_lo - x, x - occupied_hi, greaterThanEqual(dir, vec3(0.0)));
    bvec3 clear = greaterThan(gap, vec3(reach));
    bvec3 away = greaterThanEqual(abs(dir), vec3(2.0 * REACH * tan_half));
    return (clear.x && away.x) || (clear.y && away.y) || (clear.z && away.z);
}

// After a group of a light cone's samples, from the next sample's place:
// the stop test (true: the cone is done) and the jump (one texel of the
// distance image), which stops where c outgrows 2^⌈log2 c⌉ (the reach
// would grow): the larger t at which either term of its min reaches it.
bool light_jump(vec3 start, vec3 dir, float tan_half, float dn, float lift, float l1, inout float t) {
    vec3 x = start + dir * t;
    if (leaves_occupied(x, dir, t, tan_half)) return true;
    float c = footprint(t, tan_half, dn, lift, l1);
    float cap = exp2(ceil(log2(c)));
    float t_cap = max(cap / (2.0 * tan_half), (3.0 * l1 * cap + pc.params.z - lift) / dn);
    t += max(min(distance_exit(x, dir, c), t_cap - t), 0.0);
    return false;
}

// Counts a light cone's sample and, after every JUMP_EVERY-th
// (src/shader_constants.rs), takes light_jump; false once the cone is done.
bool after_light_sample(vec3 start, vec3 dir, float tan_half, float dn, float lift, float l1, inout uint since,
                        inout float t) {
    since += 1u;
    if (since < JUMP_EVERY) return true;
    since = 0u;
    return !light_jump(start, dir, tan_half, dn, lift, l1, t);
}

// A light cone: groups of JUMP_EVERY steps, each followed by light_jump.
//
// A light cone is narrow (a sun's is ~0.5°): its own footprint 2t·tan α
// stays within one voxel for the first 1/(2 tan α) voxels, where most
// light cones end. There it takes fine_step, which reads level 0 alone
// (exact filter: 8 texels where it takes 16; hardware filter: the same
// one fetch). The two phases are two loops, not a branch in one: llvmpipe would
// run both sides. The phase test is cone_step's own_footprint,
// and `since` carries a group across the phases, so the samples and jumps
// are cone_step's (exactly so where the guard step and the step differ by
// a float-exact amount, as the defaults 1 and 0.5 do: cone_step blends
// them with weight 1).
float trace_light_cone(vec3 start, vec3 dir, float tan_half, float dn, float lift, float l1) {
    float occ = 0.0;
    float t = 1.0;
    bool going = true;
    uint i = 0u;
    uint since = 0u;
    vec3 w = abs(dir);
    for (; going && i < MAX_STEPS && own_footprint(t, tan_half) <= 1.0; ++i) {
        going = fine_step(start, dir, w, t, occ) && after_light_sample(start, dir, tan_half, dn, lift, l1, since, t);
    }
    for (; going && i < MAX_STEPS; ++i) {
        going = cone_step(start, dir, tan_half, dn, lift, l1, t, occ)
             && after_light_sample(start, dir, tan_half, dn, lift, l1, since, t);
    }
    return 1.0 - occ;
}

void main() {
    uvec2 p = scattered_invocation(pc.mode.x);
    uint w = pc.size.x, h = pc.size.y;
    if (p.x >= w || p.y >= h) return;
    ivec2 ip = ivec2(p);
    uint n_sec = pc.set.y, n_lights = pc.set.z;
    uint tiles = value_tiles(n_sec, n_lights);
    vec4 position = texelFetch(position_tex, ip, 0);
    if (position.w < 0.5) {
        // Background: nothing to occlude (the upsample ignores these).
        imageStore(vis, ip, vec4(1.0, 0.0, 0.0, 0.0));
        for (uint k = 0u; k < tiles; ++k) {
            imageStore(vis, ivec2(p.x, p.y + (k + 1u) * h), vec4(1.0));
        }
        return;
    }
    vec3 n = normalize(texelFetch(normal_tex, ip, 0).xyz);
    vec3 world = position.xyz;
    grid_res = float(textureSize(voxels, 0).x);
    // The anisotropic pyramid's levels 1.. are the directional image's mips.
#if ANISOTROPIC
    top_level = float(textureQueryLevels(directional) - 1);
#else
    top_level = float(textureQueryLevels(voxels) - 1);
    // Keeps the `directional` binding in this variant too (one binding
    // list for the pass); never true.
    if (textureQueryLevels(directional) < 0) return;
#endif
    occupied_lo = imageLoad(occupied_box, ivec2(0, 0)).xyz;
    occupied_hi = imageLoad(occupied_box, ivec2(1, 0)).xyz;
    float l1 = abs(n.x) + abs(n.y) + abs(n.z);
    // Lifted so that the finest footprint (c = 1) already clears the guard.
    float lift = 1.5 * l1 + pc.params.z;
    vec3 start = (world - pc.grid.xyz) / pc.grid.w + n * lift;
    vec3 t, b;
    tangent_frame(n, t, b);

    float sec_num[MAX_CONES];
    float sec_den[MAX_CONES];
    for (uint s = 0u; s < MAX_CONES; ++s) { sec_num[s] = 0.0; sec_den[s] = 0.0; }
    float ao_num = 0.0, ao_den = 0.0;
    vec3 bent = vec3(0.0);
    for (uint j = 0u; j < MAX_CONES; ++j) {
        if (j < pc.set.x) {
            Cone cone = cones[j];
            vec3 d = normalize(t * cone.axis.x + b * cone.axis.y + n * cone.axis.z);
            float v = trace_cone(start, d, cone.shape.x, dot(d, n), lift, l1);
            float wj = cone.axis.w;
            ao_num += wj * v;
            ao_den += wj;
            bent += wj * v * d;
            uint s = cone.sector.x;
            sec_num[s] += wj * v;
            sec_den[s] += wj;
        }
    }
    float ao = ao_num / max(ao_den, 1e-30);
    float bl = length(bent);
    vec3 bent_n = bl > 1e-6 ? bent / bl : n;
    imageStore(vis, ip, vec4(ao, bent_n));
    float light_v[MAX_LIGHTS];
    for (uint l = 0u; l < n_lights; ++l) {
        vec3 d = light_dir[l].xyz;
        float dn = dot(d, n);
        // Below the horizon the light adds nothing; its cone would only
        // meet the surface itself.
        light_v[l] = dn > 0.0 ? trace_light_cone(start, d, light_radiance[l].w, dn, lift, l1) : 0.0;
    }
    for (uint k = 0u; k < tiles; ++k) {
        vec4 v = vec4(1.0);
        for (uint c = 0u; c < 4u; ++c) {
            uint j = 4u * k + c;
            if (j < n_sec) {
                v[c] = sec_num[j] / max(sec_den[j], 1e-30);
            } else if (j < n_sec + n_lights) {
                v[c] = light_v[j - n_sec];
            }
        }
        imageStore(vis, ivec2(p.x, p.y + (k + 1u) * h), v);
    }
}
