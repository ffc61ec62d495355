// The multi-irradiance integral: E_i(n) = Σ over the env texels l in sector
// i of n's tangent frame of L(l) max(n·l, 0) dω — the classic sum of
// irradiance_integrate.glsl, restricted to one sector. A direction belongs
// to the sector of its nearest cone (design.md §3).
//
// One workgroup integrates every sector of one normal at once, in three
// phases over the two-level block table: its lanes classify the coarse
// blocks (whole in one sector above the horizon: added; below: skipped;
// otherwise queued), then the queued blocks' fine blocks (the same), then
// the texels of the queued fine blocks, one texel per lane. Each phase
// hands its lanes equal shares of independent items, so the lanes of a
// SIMD group never wait on each other's refinements (an invocation per
// normal and sector walked its own tree, and on llvmpipe every lane paid
// for the refinements of all eight lanes beside it, N times over).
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
// slower on llvmpipe.)
const uint COARSE_QUEUE = 512u;
const uint FINE_QUEUE = 1024u;
shared uint coarse_queue[COARSE_QUEUE];
shared uint fine_queue[FINE_QUEUE];
shared uint coarse_queued;
shared uint fine_queued;
// Per sector and lane: each lane adds only to its own slots. With the
// queues 2 + 4 + 9 KiB, or 2 + 4 + 12 where a driver pads vec3 to 16
// bytes: within the 32 KiB of lavapipe and of desktop GPUs, above the 16
// KiB Vulkan guarantees. (Plain float slots, exactly 9 KiB, measured
// slower on llvmpipe.)
shared vec3 partial[MAX_SECTORS * SECTOR_GROUP];

uint nearest_cone(vec3 local) {
    uint best = 0u;
    float best_dot = -2.0;
    for (uint j = 0u; j < MAX_CONES; ++j) {
        if (j < pc.set.x) {
            float d = dot(cones[j].axis.xyz, local);
            if (d > best_dot) { best_dot = d; best = j; }
        }
    }
    return best;
}

// The sector holding the whole cap (axis, sine of radius), or -1, for a
// cap whose centre lies above the horizon: the table cell of the centre
// lies inside its sector by at least the cap's radius. A cap nearer a
// border than its cell's bound says is refined, not tested exactly: its
// texels are classified one by one.
int block_sector(vec3 t, vec3 b, vec3 n, vec4 cap) {
    uvec2 cell = sector_cell(vec3(dot(t, cap.xyz), dot(b, cap.xyz), dot(n, cap.xyz)));
    return uintBitsToFloat(cell.y) >= cap.w + 1e-5 ? int(cell.x) : -1;
}

// The sector of a texel direction above the horizon: the table's, unless
// its cell touches a border, then the nearest cone's (the f64 reference's
// rule). The 1e-5 covers the f32 rounding of the local direction.
uint texel_sector(vec3 local) {
    uvec2 cell = sector_cell(local);
    return uintBitsToFloat(cell.y) > 1e-5 ? cell.x : cones[nearest_cone(local)].sector.x;
}

const int SKIP = -1;
const int REFINE = -2;

// A block's fate for normal n: the sector that takes it whole (wholly above
// the horizon and inside one sector), SKIP (wholly below) or REFINE. The
// sector is asked only of blocks above the horizon (the table's domain).
int classify(vec3 n, vec3 t, vec3 b, vec4 cap) {
    int s = side(n, cap);
    if (s < 0) return SKIP;
    int sector = s > 0 ? block_sector(t, b, n, cap) : -1;
    return sector >= 0 ? sector : REFINE;
}

void add(uint sector, uint lane, vec3 v) {
    partial[sector * SECTOR_GROUP + lane] += v;
}

// Adds block `index` of the table whole, or tells the caller to queue it.
bool visit_block(vec3 n, vec3 t, vec3 b, uint index, uint lane) {
    Block blk = blocks[index];
    int fate = classify(n, t, b, blk.cone);
    if (fate >= 0) {
        add(uint(fate), lane, block_sum(n, blk));
    }
    return fate == REFINE;
}

void visit_texel(vec3 n, vec3 t, vec3 b, uint x, uint y, uint lane) {
    uint w = pc.env.x, h = pc.env.y;
    if (x < w && y < h) {
        vec3 l = angle_dir(angles[y], angles[h + x].xy);
        float c = dot(n, l);
        if (c > 0.0) {
            vec3 local = vec3(dot(t, l), dot(b, l), c);
            add(texel_sector(local), lane, weighted[y * w + x].rgb * c);
        }
    }
}

// Every lane of the workgroup calls this with the same n; afterwards
// `sector_total` reads the sums. Loops whose bounds come from shared
// counters are the same for every lane (read after a barrier), so the
// barriers inside them are reached by all.
void integrate_sectors(vec3 n, uint lane) {
    vec3 t, b;
    tangent_frame(n, t, b);
    uint cxs = pc.env.z, cys = pc.env.w, fxs = pc.map.z;
    uint fys = (pc.env.y + FINE - 1u) / FINE;
    uint fine_base = cxs * cys;
    const uint R = COARSE / FINE;
    for (uint s = 0u; s < MAX_SECTORS; ++s) {
        partial[s * SECTOR_GROUP + lane] = vec3(0.0);
    }
    if (lane == 0u) { coarse_queued = 0u; fine_queued = 0u; }
    barrier();
    for (uint base = 0u; base < fine_base; base += COARSE_QUEUE) {
        for (uint i = lane; i < COARSE_QUEUE; i += SECTOR_GROUP) {
            uint c = base + i;
            if (c < fine_base && visit_block(n, t, b, c, lane)) {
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
                    if (f.x < fxs && f.y < fys && visit_block(n, t, b, fine_base + f.y * fxs + f.x, lane)) {
                        fine_queue[atomicAdd(fine_queued, 1u)] = f.x | (f.y << 16);
                    }
                }
            }
            barrier();
            uint texels = fine_queued * FINE * FINE;
            for (uint i = lane; i < texels; i += SECTOR_GROUP) {
                uint f = fine_queue[i / (FINE * FINE)], q = i % (FINE * FINE);
                uvec2 xy = uvec2(f & 0xffffu, f >> 16) * FINE + uvec2(q % FINE, q / FINE);
                visit_texel(n, t, b, xy.x, xy.y, lane);
            }
            barrier();
            if (lane == 0u) fine_queued = 0u;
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
