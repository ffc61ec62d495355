// The multi-irradiance integral: E_i(n) = Σ over the env texels l in sector
// i of n's tangent frame of L(l) max(n·l, 0) dω — the classic sum of
// irradiance_integrate.glsl, restricted to one sector. A direction belongs
// to the sector of its nearest cone (design.md §3). Blocks are added whole
// when they lie above the horizon and inside one sector, skipped when they
// lie inside another, and refined otherwise.
#include "irradiance_integrate.glsl"
#include "frame.glsl"

#define CONES_BINDING 3
#include "cones.glsl"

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

// The sector holding the whole cap (axis, sine of radius), or -1: the cap
// lies on cone j*'s side of every bisector plane between j* (the cone
// nearest its axis) and a cone of another sector.
int block_sector(vec3 t, vec3 b, vec3 n, vec4 cap) {
    vec3 c = vec3(dot(t, cap.xyz), dot(b, cap.xyz), dot(n, cap.xyz));
    uint j0 = nearest_cone(c);
    uint s0 = cones[j0].sector.x;
    bool inside = true;
    for (uint j = 0u; j < MAX_CONES; ++j) {
        if (j < pc.set.x && cones[j].sector.x != s0) {
            inside = inside && dot(c, bisectors[j0 * MAX_CONES + j].xyz) >= cap.w + 1e-5;
        }
    }
    return inside ? int(s0) : -1;
}

vec3 texel_sum_sector(vec3 n, vec3 t, vec3 b, uint fx, uint fy, uint target) {
    uint w = pc.env.x, h = pc.env.y;
    vec3 sum = vec3(0.0);
    for (uint q = 0u; q < FINE * FINE; ++q) {
        uint x = fx * FINE + q % FINE, y = fy * FINE + q / FINE;
        if (x < w && y < h) {
            vec4 row = angles[y];
            vec2 col = angles[h + x].xy;
            vec3 l = vec3(row.y * col.x, row.x, -row.y * col.y);
            float c = dot(n, l);
            if (c > 0.0) {
                vec3 local = vec3(dot(t, l), dot(b, l), c);
                if (cones[nearest_cone(local)].sector.x == target) {
                    sum += weighted[y * w + x].rgb * c;
                }
            }
        }
    }
    return sum;
}

// Every loop that runs inside per-lane branches has a constant trip count
// (guards inside instead): see MAX_CONES.
vec3 integrate_sector(vec3 n, uint target) {
    vec3 t, b;
    tangent_frame(n, t, b);
    uint cxs = pc.env.z, cys = pc.env.w, fxs = pc.map.z;
    uint fys = (pc.env.y + FINE - 1u) / FINE;
    uint fine_base = cxs * cys;
    const uint R = COARSE / FINE;
    int want = int(target);
    vec3 sum = vec3(0.0);
    for (uint cy = 0u; cy < cys; ++cy) {
        for (uint cx = 0u; cx < cxs; ++cx) {
            Block blk = blocks[cy * cxs + cx];
            int s = side(n, blk.cone);
            int sec = s >= 0 ? block_sector(t, b, n, blk.cone) : -1;
            bool take = s > 0 && sec == want;
            bool refine = s >= 0 && !take && (sec < 0 || sec == want);
            sum += take ? block_sum(n, blk) : vec3(0.0);
            if (refine) {
                for (uint q = 0u; q < R * R; ++q) {
                    uint fx = cx * R + q % R, fy = cy * R + q / R;
                    if (fx < fxs && fy < fys) {
                        Block f = blocks[fine_base + fy * fxs + fx];
                        int fs = side(n, f.cone);
                        int fsec = fs >= 0 ? block_sector(t, b, n, f.cone) : -1;
                        bool ftake = fs > 0 && fsec == want;
                        bool texels = fs >= 0 && !ftake && (fsec < 0 || fsec == want);
                        sum += ftake ? block_sum(n, f) : vec3(0.0);
                        if (texels) {
                            sum += texel_sum_sector(n, t, b, fx, fy, target);
                        }
                    }
                }
            }
        }
    }
    return max(sum, vec3(0.0));
}
