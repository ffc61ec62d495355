// The multi-irradiance integral: E_i(n) = Σ over the env texels l in sector
// i of n's tangent frame of L(l) max(n·l, 0) dω — the classic sum of
// irradiance_integrate.glsl, restricted to one sector. A direction belongs
// to the sector of its nearest cone (design.md §3).
//
// One workgroup integrates every sector of one normal at once, in three
// phases over the two-level block table: its lanes classify the coarse
// blocks (whole in one sector above the horizon: added; below: skipped;
// otherwise queued), then the queued blocks' fine blocks (the same), then
// the texels of the queued fine blocks, one fine block per lane. Each phase
// hands its lanes equal shares of independent items, so the lanes of a
// SIMD group never wait on each other's refinements (an invocation per
// normal and sector walked its own tree, and on llvmpipe every lane paid
// for the refinements of all eight lanes beside it, N times over).
//
// Blocks are classified with the sector table (sector_cells.glsl): a fine
// block exactly, against the candidate cones its centre's cell lists; a
// coarse one by the cell's margin bound. A refined fine block's texels
// compare only those candidates, not all K: llvmpipe runs both sides of a
// branch, so a per-texel fallback to every cone cost every texel the loop.
#include "irradiance_integrate.glsl"
#include "frame.glsl"

#define CONES_BINDING 3
#include "cones.glsl"
#define SECTOR_CELLS_BINDING 4
#include "sector_cells.glsl"

// Lanes per normal. The includers take this local size; the Rust side
// reads it back from the SPIR-V.
#define SECTOR_GROUP 32u
layout(local_size_x = SECTOR_GROUP) in;

// Queues of blocks to refine, as x | y << 16 (the later phases then need no
// integer division by the table width, which SIMD units do lane by lane).
// Each round visits at most as many blocks as its queue holds. (One
// segment per lane instead of the shared counters' atomics was tried: 10 %
// slower on llvmpipe.) A fine block's entry also carries its candidate
// cones; one whose cell lists more than MAX_CANDIDATES, or whose cap is
// wider than the lists' reach (maps under 512×256), goes to the wide queue,
// whose texels compare all K cones.
const uint COARSE_QUEUE = 512u;
const uint FINE_QUEUE = 512u;
shared uint coarse_queue[COARSE_QUEUE];
shared uvec2 fine_queue[FINE_QUEUE];
shared uint wide_queue[FINE_QUEUE];
shared uint coarse_queued;
shared uint fine_queued;
shared uint wide_queued;
// Per sector and lane: each lane adds only to its own slots. With the
// queues 2 + 4 + 2 + 9 KiB, or 12 for the sums where a driver pads vec3 to
// 16 bytes: within the 32 KiB of lavapipe and of desktop GPUs, above the 16
// KiB Vulkan guarantees. (Plain float slots measured slower on llvmpipe.)
shared vec3 partial[MAX_SECTORS * SECTOR_GROUP];
// The cone axes in world space for this workgroup's frame, sector in w (as
// bits): texels are world directions.
shared vec4 world_cones[MAX_CONES];

const uint MAX_CANDIDATES = 4u;
// Sine of the widest cap the candidate lists serve.
const float REACH_SINE = sin(float(SECTOR_CANDIDATE_REACH_MRAD) * 1e-3);

vec3 cone_axis(uint j) { return world_cones[j].xyz; }
// The four cone indices of a candidate list (sector_cells.glsl, z).
uvec4 candidate_cones(uint packed) { return (uvec4(packed) >> uvec4(0u, 8u, 16u, 24u)) & 0xffu; }
uint cone_sector(uint j) { return floatBitsToUint(world_cones[j].w); }

// The nearest cone to a world direction (first of equals, as the f64 rule).
uint nearest_cone(vec3 l) {
    uint best = 0u;
    float best_dot = -2.0;
    for (uint j = 0u; j < MAX_CONES; ++j) {
        if (j < pc.set.x) {
            float d = dot(cone_axis(j), l);
            if (d > best_dot) { best_dot = d; best = j; }
        }
    }
    return best;
}

void add(uint sector, uint lane, vec3 v) {
    partial[sector * SECTOR_GROUP + lane] += v;
}

// The signed sine distance from c to the plane between cone axes p and q
// (positive on p's side), or 4 (beyond any sine) for cones of one sector.
float border_gap(vec3 c, vec3 p, vec3 q, bool same) {
    vec3 u = p - q;
    return same ? 4.0 : dot(c, u) * inversesqrt(max(dot(u, u), 1e-30));
}

// The sector that holds the whole cap (local unit axis c, sine of radius
// sr) with candidates `packed` (all that can be nearest in it), or -1: the
// margin g_s of design.md §3 over the candidates only, exact where the
// table's cell bound is not (a cap's nearest cone is among them, so some
// candidate of s nearer than every candidate outside s across the cap
// puts the cap in s).
int candidate_sector(vec3 c, float sr, uint packed) {
    uvec4 j = candidate_cones(packed);
    uint j0 = j.x, j1 = j.y, j2 = j.z, j3 = j.w;
    vec3 a0 = cones[j0].axis.xyz, a1 = cones[j1].axis.xyz, a2 = cones[j2].axis.xyz, a3 = cones[j3].axis.xyz;
    uint s0 = cones[j0].sector.x, s1 = cones[j1].sector.x, s2 = cones[j2].sector.x, s3 = cones[j3].sector.x;
    float g01 = border_gap(c, a0, a1, s0 == s1), g02 = border_gap(c, a0, a2, s0 == s2);
    float g03 = border_gap(c, a0, a3, s0 == s3), g12 = border_gap(c, a1, a2, s1 == s2);
    float g13 = border_gap(c, a1, a3, s1 == s3), g23 = border_gap(c, a2, a3, s2 == s3);
    // Reversed pairs: the other side of the same plane (4 stays 4).
    float g10 = g01 >= 4.0 ? 4.0 : -g01, g20 = g02 >= 4.0 ? 4.0 : -g02, g30 = g03 >= 4.0 ? 4.0 : -g03;
    float g21 = g12 >= 4.0 ? 4.0 : -g12, g31 = g13 >= 4.0 ? 4.0 : -g13, g32 = g23 >= 4.0 ? 4.0 : -g23;
    float need = sr + 1e-5;
    if (min(g01, min(g02, g03)) >= need) return int(s0);
    if (min(g10, min(g12, g13)) >= need) return int(s1);
    if (min(g20, min(g21, g23)) >= need) return int(s2);
    if (min(g30, min(g31, g32)) >= need) return int(s3);
    return -1;
}

// Adds block `index` of the table whole (wholly above the horizon and its
// cap inside one sector), skips it (wholly below), or returns true to
// refine it, with the candidate cones of the cell of its centre: (bytes,
// count), count above MAX_CANDIDATES where the list does not serve this
// cap. A cap the list serves is tested exactly against the candidates;
// a wider one (coarse blocks) against the cell's margin bound. The sector
// is asked only of blocks above the horizon (the table's domain); the
// candidates also serve a centre below it, whose cell is its mirror's,
// nearer to every texel above.
bool visit_block(vec3 n, vec3 t, vec3 b, uint index, uint lane, out uvec2 candidates) {
    // The sums and the candidates' cones are read only where needed (no
    // gain measured on llvmpipe; a GPU skips the loads of idle lanes).
    vec4 cap = blocks[index].cone;
    int s = side(n, cap);
    vec3 local = vec3(dot(t, cap.xyz), dot(b, cap.xyz), dot(n, cap.xyz));
    uvec4 cell = sector_cell(local);
    bool serves = cap.w <= REACH_SINE && cell.w <= MAX_CANDIDATES;
    bool bound = uintBitsToFloat(cell.y) >= cap.w + 1e-5;
    int exact = -1;
    if (s > 0 && serves && !bound) {
        exact = candidate_sector(local, cap.w, cell.z);
    }
    bool whole = s > 0 && (exact >= 0 || bound);
    if (whole) {
        add(exact >= 0 ? uint(exact) : cell.x, lane, block_sum(n, blocks[index]));
    }
    candidates = uvec2(cell.z, serves ? cell.w : MAX_CANDIDATES + 1u);
    return s == 0 || (s > 0 && !whole);
}

vec3 texel_dir(uint x, uint y) {
    return angle_dir(angles[y], angles[pc.env.y + x].xy);
}

// L dω max(n·l, 0) of a texel, 0 outside the map.
vec3 texel_term(vec3 n, vec3 l, uint x, uint y) {
    uint w = pc.env.x, h = pc.env.y;
    float c = dot(n, l);
    return (x < w && y < h && c > 0.0) ? weighted[min(y, h - 1u) * w + min(x, w - 1u)].rgb * c : vec3(0.0);
}

// The texels of a fine block whose candidates are `packed`: one lane walks
// all FINE² of them with the candidates' axes in registers, keeps a sum per
// candidate and adds each to its sector once. The block's four column
// angles are read once (FINE is 4: src/passes/env_tables.rs asserts it).
void visit_fine_texels(vec3 n, uvec2 entry, uint lane) {
    uvec2 origin = uvec2(entry.x & 0xffffu, entry.x >> 16) * FINE;
    uvec4 c = candidate_cones(entry.y);
    uint c0 = c.x, c1 = c.y, c2 = c.z, c3 = c.w;
    vec3 a0 = cone_axis(c0), a1 = cone_axis(c1), a2 = cone_axis(c2), a3 = cone_axis(c3);
    vec3 s0 = vec3(0.0), s1 = vec3(0.0), s2 = vec3(0.0), s3 = vec3(0.0);
    uint w = pc.env.x, h = pc.env.y;
    vec2 col0 = angles[h + min(origin.x, w - 1u)].xy;
    vec2 col1 = angles[h + min(origin.x + 1u, w - 1u)].xy;
    vec2 col2 = angles[h + min(origin.x + 2u, w - 1u)].xy;
    vec2 col3 = angles[h + min(origin.x + 3u, w - 1u)].xy;
    for (uint i = 0u; i < FINE * FINE; ++i) {
        uint tx = i % FINE, x = origin.x + tx, y = origin.y + i / FINE;
        vec4 row = angles[min(y, h - 1u)];
        vec2 col = tx == 0u ? col0 : tx == 1u ? col1 : tx == 2u ? col2 : col3;
        vec3 l = angle_dir(row, col);
        vec3 v = texel_term(n, l, x, y);
        // The nearest candidate, the first of equals (a duplicate never wins).
        float d0 = dot(a0, l), d1 = dot(a1, l), d2 = dot(a2, l), d3 = dot(a3, l);
        float best = max(max(d0, d1), max(d2, d3));
        bool w0 = d0 == best, w1 = !w0 && d1 == best, w2 = !w0 && !w1 && d2 == best;
        bool w3 = !w0 && !w1 && !w2;
        s0 += w0 ? v : vec3(0.0);
        s1 += w1 ? v : vec3(0.0);
        s2 += w2 ? v : vec3(0.0);
        s3 += w3 ? v : vec3(0.0);
    }
    add(cone_sector(c0), lane, s0);
    add(cone_sector(c1), lane, s1);
    add(cone_sector(c2), lane, s2);
    add(cone_sector(c3), lane, s3);
}

// Texel `i` of the wide queue's blocks, against every cone.
void visit_wide_texel(vec3 n, uint i, uint lane) {
    uint f = wide_queue[i / (FINE * FINE)], q = i % (FINE * FINE);
    uvec2 xy = uvec2(f & 0xffffu, f >> 16) * FINE + uvec2(q % FINE, q / FINE);
    vec3 l = texel_dir(min(xy.x, pc.env.x - 1u), min(xy.y, pc.env.y - 1u));
    add(cone_sector(nearest_cone(l)), lane, texel_term(n, l, xy.x, xy.y));
}

// Every lane of the workgroup calls this with the same n; afterwards
// `sector_total` reads the sums. Loops whose bounds come from shared
// counters are the same for every lane (read after a barrier), so the
// barriers inside them are reached by all.
void integrate_sectors(vec3 n, uint lane) {
    uint cxs = pc.env.z, cys = pc.env.w, fxs = pc.map.z;
    uint fys = (pc.env.y + FINE - 1u) / FINE;
    uint fine_base = cxs * cys;
    const uint R = COARSE / FINE;
    for (uint s = 0u; s < MAX_SECTORS; ++s) {
        partial[s * SECTOR_GROUP + lane] = vec3(0.0);
    }
    vec3 t, b;
    tangent_frame(n, t, b);
    if (lane < MAX_CONES) {
        vec3 a = cones[lane].axis.xyz;
        world_cones[lane] = vec4(t * a.x + b * a.y + n * a.z, uintBitsToFloat(cones[lane].sector.x));
    }
    if (lane == 0u) { coarse_queued = 0u; fine_queued = 0u; wide_queued = 0u; }
    barrier();
    uvec2 k;
    for (uint base = 0u; base < fine_base; base += COARSE_QUEUE) {
        for (uint i = lane; i < COARSE_QUEUE; i += SECTOR_GROUP) {
            uint c = base + i;
            if (c < fine_base && visit_block(n, t, b, c, lane, k)) {
                coarse_queue[atomicAdd(coarse_queued, 1u)] = (c % cxs) | ((c / cxs) << 16);
            }
        }
        barrier();
        uint items = coarse_queued * R * R;
        for (uint first = 0u; first < items; first += FINE_QUEUE) {
            for (uint i = lane; i < FINE_QUEUE; i += SECTOR_GROUP) {
                uint item = first + i;
                if (item < items) {
                    uint c = coarse_queue[item / (R * R)], q = item % (R * R);
                    uvec2 f = uvec2(c & 0xffffu, c >> 16) * R + uvec2(q % R, q / R);
                    if (f.x < fxs && f.y < fys && visit_block(n, t, b, fine_base + f.y * fxs + f.x, lane, k)) {
                        uint at = f.x | (f.y << 16);
                        if (k.y > MAX_CANDIDATES) {
                            wide_queue[atomicAdd(wide_queued, 1u)] = at;
                        } else {
                            fine_queue[atomicAdd(fine_queued, 1u)] = uvec2(at, k.x);
                        }
                    }
                }
            }
            barrier();
            for (uint i = lane; i < fine_queued; i += SECTOR_GROUP) {
                visit_fine_texels(n, fine_queue[i], lane);
            }
            for (uint i = lane; i < wide_queued * FINE * FINE; i += SECTOR_GROUP) {
                visit_wide_texel(n, i, lane);
            }
            barrier();
            if (lane == 0u) { fine_queued = 0u; wide_queued = 0u; }
            barrier();
        }
        if (lane == 0u) coarse_queued = 0u;
        barrier();
    }
}

// E_s after `integrate_sectors` (any lane may read any sector).
vec3 sector_total(uint s) {
    vec3 sum = vec3(0.0);
    for (uint lane = 0u; lane < SECTOR_GROUP; ++lane) {
        sum += partial[s * SECTOR_GROUP + lane];
    }
    return max(sum, vec3(0.0));
}
