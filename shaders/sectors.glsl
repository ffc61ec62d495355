// The multi-irradiance integral: E_i(n) = Σ over the env texels l in sector
// i of n's tangent frame of L(l) max(n·l, 0) dω — the classic sum of
// irradiance_integrate.glsl, restricted to one sector. A direction belongs
// to the sector of its nearest cone (design.md §3).
//
// Row by row. A row of the lat-long map is a circle of latitude; along it a
// texel's sector changes only where the circle crosses a sector border (an
// arc of a great circle, src/hemisphere/sector_borders.rs) and its horizon
// only where it crosses n's horizon. Those crossings, solved in closed form
// and settled on the texels either side, cut the row into runs of texels
// with one sector and one side of the horizon. A run's sum is linear in n:
// Σ L dω (n·l) = dω (n_y cos θ ΣL + sin θ (n_x ΣL sin φ − n_z ΣL cos φ)),
// read from the row's prefix sums (env_tables.glsl, `rows_high` and
// `rows_low`) as two differences. The run's sector is its middle texel's.
// So a normal costs its rows times their crossings, not the texels near its
// borders.
//
// One workgroup per normal; each lane takes every SECTOR_GROUP-th row.
#include "common.glsl"
#include "env_tables.glsl"
#include "frame.glsl"

layout(std430, set = 0, binding = 0) readonly buffer Angles { vec4 angles[]; };
layout(std430, set = 0, binding = 1) readonly buffer RowsHigh { float rows_high[]; };
layout(std430, set = 0, binding = 2) readonly buffer RowsLow { float rows_low[]; };
#define CONES_BINDING 3
#include "cones.glsl"
#define SECTOR_CELLS_BINDING 4
#include "sector_cells.glsl"
// The borders in the local frame (`GpuBorder` in src/passes/tables.rs):
// plane xyz, w: half-length; mid xyz.
struct Border {
    vec4 plane;
    vec4 mid;
};
layout(std430, set = 0, binding = 5) readonly buffer Borders { Border borders[]; };

#include "env_push.glsl"

// Lanes per normal. The includers take this local size; the Rust side
// reads it back from the SPIR-V.
#define SECTOR_GROUP 32u
layout(local_size_x = SECTOR_GROUP) in;
// One lane places each cone in world space (`integrate_sectors`): at
// least MAX_CONES lanes (EnvSectorsPass::new checks).

// A row's breakpoints, sorted, as 16-bit texel indices two to a word: at
// most two per border and two for the horizon.
const uint MAX_BREAKS = 2u * MAX_SECTOR_BORDERS + 2u;
const uint BREAK_WORDS = (MAX_BREAKS + 1u) / 2u;
shared uint breaks[SECTOR_GROUP * BREAK_WORDS];
// Per sector and lane: each lane adds only to its own slots. (Plain float
// slots measured slower on llvmpipe; a per-invocation array of sums lost
// energy on Mesa 22.3.)
shared vec3 partial[MAX_SECTORS * SECTOR_GROUP];
// The cone axes in world space for this workgroup's frame, sector in w (as
// bits): texels are world directions.
shared vec4 world_cones[MAX_CONES];
// Per border in world space: (plane, 1/ρ), (mid, cos of the extended
// half-length, −2 for a whole circle), (lowest and highest y the reach
// covers): see `cut_row`.
const uint BORDER_VEC4S = 3u;
shared vec4 world_borders[MAX_SECTOR_BORDERS * BORDER_VEC4S];

// Arcs are extended by this many texel widths (at the equator) past their
// ends: a row that passes a Voronoi vertex between two texel centres
// changes cells by the bisector of the texels' own nearest cones, which
// can meet the row just past the end of their edge.
const float BORDER_REACH_TEXELS = 4.0;

vec3 cone_axis(uint j) { return world_cones[j].xyz; }
uint cone_sector(uint j) { return floatBitsToUint(world_cones[j].w); }

// The sector of a world direction above the horizon: that of the nearest of
// its table cell's candidates (the first of equals).
uint texel_sector(vec3 n, vec3 t, vec3 b, vec3 l) {
    uvec4 cell = sector_cell(vec3(dot(t, l), dot(b, l), dot(n, l)));
    uint best = cell.x & 0xffu;
    float top = dot(cone_axis(best), l);
    for (uint k = 1u; k < cell.z; ++k) {
        uint j = ((k < 4u ? cell.x : cell.y) >> (8u * (k & 3u))) & 0xffu;
        float d = dot(cone_axis(j), l);
        best = d > top ? j : best;
        top = max(top, d);
    }
    return cone_sector(best);
}

vec3 texel_dir(vec4 row, uint x) {
    return angle_dir(row, angles[pc.env.y + x].xy);
}

uint break_at(uint lane, uint i) {
    uint word = breaks[lane * BREAK_WORDS + (i >> 1u)];
    return (i & 1u) == 0u ? (word & 0xffffu) : (word >> 16u);
}

void set_break(uint lane, uint i, uint x) {
    uint at = lane * BREAK_WORDS + (i >> 1u);
    uint word = breaks[at];
    x &= 0xffffu;  // widths are at most 65535 (EnvTables refuses wider maps)
    breaks[at] = (i & 1u) == 0u ? ((word & 0xffff0000u) | x) : ((word & 0xffffu) | (x << 16u));
}

// Inserts texel index x into the lane's sorted breakpoints.
void insert_break(uint lane, inout uint count, uint x) {
    uint i = count;
    while (i > 0u && break_at(lane, i - 1u) > x) {
        set_break(lane, i, break_at(lane, i - 1u));
        --i;
    }
    set_break(lane, i, x);
    ++count;
}

// Column x of a row, wrapped once each way (no integer division).
int wrap_column(int x) {
    int w = int(pc.env.x);
    return x < 0 ? x + w : (x >= w ? x - w : x);
}

bool above(vec3 u, vec4 row, int x) {
    x = wrap_column(x);
    return dot(u, texel_dir(row, uint(x))) > 0.0;
}

// Where plane u (through the origin) cuts the row between texels: the
// first texel whose centre lies past φ, unless the texels either side of
// that boundary (u·l) lie on one side: then the closed form rounded past a
// texel centre, and the boundary moves one texel towards the nearer
// centre. The texels decide, as the per-texel rule would. Returns 0 for
// none (the row's own ends are breakpoints already). Selects, not
// branches (llvmpipe runs both sides of a branch).
uint settle(vec3 u, vec4 row, float phi) {
    int w = int(pc.env.x);
    float at = (phi / (2.0 * PI) + 0.5) * float(w) - 0.5;
    int x = int(floor(at)) + 1;
    bool same = above(u, row, x - 1) == above(u, row, x);
    x += same ? (fract(at) < 0.5 ? -1 : 1) : 0;
    return uint(wrap_column(x));
}

// The row's crossings of plane u, given 1/ρ of its (u_x, −u_z) part (whose
// direction is (sin ψ, cos ψ)) in plane.w: on the row, u·l = sin θ ρ
// cos(φ − ψ) + u_y cos θ. Border crossings count only within the arc's extended
// half-length (mid.w, its cosine, against mid) and above −reach of the
// horizon; mid.w ≤ −1 (the horizon, or an arc that wraps the whole circle)
// counts everywhere. A row that only grazes the plane (|r| within 1e-5 of
// 1, where f32 may round a chord of a few texels away) still gets both
// crossings at the touching point, and `settle` puts them where the
// texels change side.
void cut_row(vec3 n, vec4 row, vec4 plane, vec4 mid, float reach, uint lane, inout uint count) {
    vec2 trig = vec2(plane.x, -plane.z) * plane.w;
    float r = -plane.y * row.x * plane.w / max(row.y, 1e-30);
    if (!(abs(r) < 1.0 + 1e-5)) return;
    float s = sqrt(max(1.0 - r * r, 0.0));
    for (int k = 0; k < 2; ++k) {
        float side = k == 0 ? 1.0 : -1.0;
        // φ = ψ ± acos r, its sine and cosine by the angle sum.
        float sin_phi = trig.x * r + side * trig.y * s;
        float cos_phi = trig.y * r - side * trig.x * s;
        vec3 at = vec3(row.y * sin_phi, row.x, -row.y * cos_phi);
        if (mid.w <= -1.0 || (dot(at, mid.xyz) >= mid.w && dot(at, n) >= -reach)) {
            uint x = settle(plane.xyz, row, atan(sin_phi, cos_phi));
            if (x != 0u) insert_break(lane, count, x);
        }
    }
}

// A row's prefix sums at one texel boundary (env_tables.glsl): Σ L dω,
// Σ L dω sin φ, Σ L dω cos φ, each as high and low parts.
struct Prefix {
    vec3 h1, hs, hc, l1, ls, lc;
};

vec3 high_vec3(uint at) { return vec3(rows_high[at], rows_high[at + 1u], rows_high[at + 2u]); }
vec3 low_vec3(uint at) { return vec3(rows_low[at], rows_low[at + 1u], rows_low[at + 2u]); }

// The low parts only where the row's flag asks for them (env_tables.glsl):
// they are half the loads, and a smooth row's sums do not need them. Never
// asked for x = 0, whose low entry holds the flag (the sums there are 0).
Prefix prefix_at(uint y, uint x, bool low) {
    uint at = row_entry(y, x, pc.env.x);
    Prefix p = Prefix(high_vec3(at), high_vec3(at + 3u), high_vec3(at + 6u), vec3(0.0), vec3(0.0), vec3(0.0));
    if (low) {
        p.l1 = low_vec3(at);
        p.ls = low_vec3(at + 3u);
        p.lc = low_vec3(at + 6u);
    }
    return p;
}

// Σ L dω (n·l) over the texels between two boundaries of one row.
vec3 run_sum(vec3 n, vec4 row, Prefix a, Prefix b) {
    vec3 d1 = (b.h1 - a.h1) + (b.l1 - a.l1);
    vec3 ds = (b.hs - a.hs) + (b.ls - a.ls);
    vec3 dc = (b.hc - a.hc) + (b.lc - a.lc);
    return n.y * row.x * d1 + row.y * (n.x * ds - n.z * dc);
}

void integrate_row(vec3 n, vec3 t, vec3 b, uint y, float reach, uint lane) {
    vec4 row = angles[y];
    // Wholly below the horizon: n·l ≤ n_y cos θ + sin θ |(n_x, n_z)|.
    float rho = length(n.xz);
    if (n.y * row.x + row.y * rho <= 0.0) return;
    uint w = pc.env.x;
    uint count = 0u;
    // The horizon: plane n, no ends.
    if (rho > 1e-20) {
        cut_row(n, row, vec4(n, 1.0 / rho), vec4(0.0, 0.0, 0.0, -2.0), reach, lane, count);
    }
    // The borders whose arcs reach this row's latitude, as bits, then
    // just those: on llvmpipe a branch costs both sides, so skipping the
    // others inside one loop would cost as much as cutting them.
    uvec3 bits = uvec3(0u);
    for (uint k = 0u; k < pc.set.z; ++k) {
        vec4 range = world_borders[BORDER_VEC4S * k + 2u];
        uint bit = row.x >= range.x && row.x <= range.y ? 1u << (k & 31u) : 0u;
        bits |= uvec3(k >> 5u == 0u, k >> 5u == 1u, k >> 5u == 2u) * bit;
    }
    for (uint word = 0u; word < 3u; ++word) {
        uint left = bits[word];
        while (left != 0u) {
            uint k = 32u * word + uint(findLSB(left));
            left &= left - 1u;
            cut_row(n, row, world_borders[BORDER_VEC4S * k], world_borders[BORDER_VEC4S * k + 1u], reach, lane, count);
        }
    }
    // Each run's end is the next one's start: one prefix read per breakpoint
    // (the sums at texel boundary 0 are zeros).
    bool low = rows_low[row_entry(y, 0u, w)] != 0.0;
    uint a = 0u;
    Prefix start = Prefix(vec3(0.0), vec3(0.0), vec3(0.0), vec3(0.0), vec3(0.0), vec3(0.0));
    for (uint i = 0u; i <= count; ++i) {
        uint e = i < count ? break_at(lane, i) : w;
        Prefix end = prefix_at(y, e, low);
        vec3 l = texel_dir(row, (a + e - 1u) / 2u);
        if (e > a && dot(n, l) > 0.0) {
            partial[texel_sector(n, t, b, l) * SECTOR_GROUP + lane] += run_sum(n, row, start, end);
        }
        a = e;
        start = end;
    }
}

// Border k of the table in world space, with what `cut_row` needs of it.
void place_border(uint k, vec3 n, vec3 t, vec3 b, float reach) {
    Border src = borders[k];
    vec3 u = normalize(t * src.plane.x + b * src.plane.y + n * src.plane.z);
    vec3 m = normalize(t * src.mid.x + b * src.mid.y + n * src.mid.z);
    float half_len = src.plane.w + reach;
    float rho = max(length(u.xz), 1e-20);
    // The y-range of the extended arc: its ends, and the circle's highest
    // and lowest points where the arc reaches them.
    vec3 e = cross(u, m);
    float h = min(half_len, PI);
    float y0 = m.y * cos(h) - e.y * sin(h), y1 = m.y * cos(h) + e.y * sin(h);
    float top = length(vec2(m.y, e.y));
    float s_top = atan(e.y, m.y);
    float lo = min(y0, y1), hi = max(y0, y1);
    if (abs(s_top) <= h) hi = top;
    if (PI - abs(s_top) <= h) lo = -top;
    world_borders[BORDER_VEC4S * k] = vec4(u, 1.0 / rho);
    world_borders[BORDER_VEC4S * k + 1u] = vec4(m, half_len >= PI ? -2.0 : cos(half_len));
    // Widened against the rounding of the rows' cos θ.
    world_borders[BORDER_VEC4S * k + 2u] = vec4(lo - 1e-4, hi + 1e-4, 0.0, 0.0);
}

// Every lane of the workgroup calls this with the same n; afterwards
// `sector_total` reads the sums.
void integrate_sectors(vec3 n, uint lane) {
    for (uint s = 0u; s < MAX_SECTORS; ++s) {
        partial[s * SECTOR_GROUP + lane] = vec3(0.0);
    }
    // The frame is the world's, the one the tracer builds at this normal;
    // the texels are the map's. From here on every direction, the frame's
    // included, is the map's (where the comments say world, they mean the
    // environment's directions, not the local frame's).
    vec3 t, b;
    tangent_frame(n, t, b);
    n = map_direction(n);
    t = map_direction(t);
    b = map_direction(b);
    if (lane < MAX_CONES) {
        vec3 a = cones[lane].axis.xyz;
        world_cones[lane] = vec4(t * a.x + b * a.y + n * a.z, uintBitsToFloat(cones[lane].sector.x));
    }
    float reach = BORDER_REACH_TEXELS * (2.0 * PI) / float(pc.env.x);
    for (uint k = lane; k < MAX_SECTOR_BORDERS; k += SECTOR_GROUP) {
        if (k < pc.set.z) place_border(k, n, t, b, reach);
    }
    barrier();
    for (uint y = lane; y < pc.env.y; y += SECTOR_GROUP) {
        integrate_row(n, t, b, y, reach, lane);
    }
    barrier();
}

// E_s after `integrate_sectors` (any lane may read any sector).
vec3 sector_total(uint s) {
    vec3 sum = vec3(0.0);
    for (uint lane = 0u; lane < SECTOR_GROUP; ++lane) {
        sum += partial[s * SECTOR_GROUP + lane];
    }
    return max(sum, vec3(0.0));
}
