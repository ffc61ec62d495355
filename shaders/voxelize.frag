#version 460
// One pixel = one voxel column along the dominant axis. Writes every voxel
// of the column the triangle can touch: the plane's depth range over the
// whole pixel square (not one depth), clamped to the triangle's own range.
#include "voxel_common.glsl"

layout(set = 0, binding = 1, r8) uniform writeonly image3D voxels;
// Coverage: per voxel, the fraction of its face along x, y and z that the
// triangles inside it cover, summed in 8-bit fields of COVERAGE_SCALE per
// face, and per axis whether a piece faced + or − along it (bits 24..29;
// src/passes/voxelize.rs, COVERAGE_FORMAT).
layout(set = 0, binding = 2, r32ui) uniform uimage3D coverage;

layout(location = 0) flat in vec4 g_edge0;
layout(location = 1) flat in vec4 g_edge1;
layout(location = 2) flat in vec4 g_edge2;
layout(location = 3) flat in vec4 g_aabb;
layout(location = 4) flat in vec4 g_plane;
layout(location = 5) flat in vec4 g_origin;
layout(location = 6) flat in uint g_axis;

// Whether the closed pixel square [px, px+1]² lies wholly outside an edge.
bool outside(vec4 e, vec2 px) {
    float nearest = dot(e.xy, px) + min(e.x, 0.0) + min(e.y, 0.0);
    return nearest > e.z + e.w;
}

// Sutherland-Hodgman: the convex polygon p[0..n) clipped to dot(h.xy, q) <= h.z.
void clip(inout vec2 p[10], inout int n, vec3 h) {
    vec2 o[10];
    int m = 0;
    for (int i = 0; i < 10; ++i) {
        if (i >= n) break;
        vec2 a = p[i], b = p[(i + 1) % n];
        float da = dot(h.xy, a) - h.z, db = dot(h.xy, b) - h.z;
        if (da <= 0.0 && m < 10) o[m++] = a;
        if ((da < 0.0) != (db < 0.0) && da != db && m < 10) o[m++] = mix(a, b, da / (da - db));
    }
    for (int i = 0; i < 10; ++i) p[i] = o[i];
    n = m;
}

float area(vec2 p[10], int n) {
    float s = 0.0;
    for (int i = 0; i < 10; ++i) {
        if (i >= n) break;
        vec2 a = p[i], b = p[(i + 1) % n];
        s += a.x * b.y - a.y * b.x;
    }
    return 0.5 * abs(s);
}

void main() {
    vec2 px = floor(gl_FragCoord.xy);
    if (px.x > g_aabb.z + XY_MARGIN || px.x + 1.0 < g_aabb.x - XY_MARGIN ||
        px.y > g_aabb.w + XY_MARGIN || px.y + 1.0 < g_aabb.y - XY_MARGIN) {
        return;
    }
    if (outside(g_edge0, px) || outside(g_edge1, px) || outside(g_edge2, px)) {
        return;
    }
    float zmin = g_origin.z, zmax = g_origin.w;
    if ((g_axis & 4u) == 0u) {
        // The plane is linear: its extremes over the square are at corners.
        vec2 d = px - g_origin.xy;
        float z00 = g_plane.x + g_plane.y * d.x + g_plane.z * d.y;
        float zx = g_plane.y, zy = g_plane.z;
        float lo = z00 + min(zx, 0.0) + min(zy, 0.0);
        float hi = z00 + max(zx, 0.0) + max(zy, 0.0);
        zmin = max(zmin, lo - g_plane.w);
        zmax = min(zmax, hi + g_plane.w);
    }
    int r = int(pc.params.x);
    // Closed boxes: a depth exactly on a voxel plane touches both voxels.
    int k0 = max(int(floor(zmin - Z_MARGIN)), 0);
    int k1 = min(int(floor(zmax + Z_MARGIN)), r - 1);
    uint axis = g_axis & 3u;
    ivec3 lo = ivec3(pc.clip_min.xyz), hi = ivec3(pc.clip_max.xyz);
    // The triangle's projection inside this pixel square.
    vec2 base[10];
    base[0] = px; base[1] = px + vec2(1.0, 0.0); base[2] = px + vec2(1.0); base[3] = px + vec2(0.0, 1.0);
    int nb = 4;
    clip(base, nb, g_edge0.xyz);
    clip(base, nb, g_edge1.xyz);
    clip(base, nb, g_edge2.xyz);
    bool sliver = (g_axis & 4u) != 0u;
    // The normal's signs along u, v (the projection) and w (dominant):
    // n ∝ (−dz/dx, −dz/dy, 1) times the sign of its w component.
    float sw = (g_axis & 8u) != 0u ? -1.0 : 1.0;
    vec3 facing = unswizzle(vec3(-g_plane.y * sw, -g_plane.z * sw, sw), axis);
    float c0 = g_plane.x - g_plane.y * g_origin.x - g_plane.z * g_origin.y;
    vec3 slope = vec3(abs(g_plane.y), abs(g_plane.z), 1.0);
    for (int k = k0; k <= k1; ++k) {
        ivec3 v = unswizzle(ivec3(ivec2(px), k), axis);
        if (all(greaterThanEqual(v, lo)) && all(lessThan(v, hi))) {
            imageStore(voxels, v, vec4(1.0));
            if (!sliver && nb >= 3) {
                vec2 q[10] = base;
                int n = nb;
                // k <= z(q) <= k + 1, z(q) = c0 + dzdx x + dzdy y, widened
                // by Z_MARGIN as the occupancy is: a sheet on the plane
                // between two voxels covers both (src/voxel/coverage.rs).
                clip(q, n, vec3(-g_plane.y, -g_plane.z, c0 - float(k) + Z_MARGIN));
                clip(q, n, vec3(g_plane.y, g_plane.z, float(k + 1) + Z_MARGIN - c0));
                float a = n >= 3 ? area(q, n) : 0.0;
                vec3 c = min(unswizzle(a * slope, axis), vec3(1.0));
                uvec3 f = uvec3(round(c * float(COVERAGE_SCALE)));
                if (any(greaterThan(f, uvec3(0u)))) {
                    imageAtomicAdd(coverage, v, f.x | (f.y << 8) | (f.z << 16));
                    uint flags = 0u;
                    for (int a = 0; a < 3; ++a) {
                        if (f[a] > 0u) flags |= 1u << (24 + 2 * a + (facing[a] < 0.0 ? 1 : 0));
                    }
                    imageAtomicOr(coverage, v, flags);
                }
            }
        }
    }
}
