#version 460
// One pixel = one voxel column along the dominant axis. Writes every voxel
// of the column the triangle can touch: the plane's depth range over the
// whole pixel square (not one depth), clamped to the triangle's own range.
#include "voxel_common.glsl"

layout(set = 0, binding = 1, r8) uniform writeonly image3D voxels;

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
    if (g_axis < 4u) {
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
    for (int k = k0; k <= k1; ++k) {
        ivec3 v = unswizzle(ivec3(ivec2(px), k), axis);
        if (all(greaterThanEqual(v, lo)) && all(lessThan(v, hi))) {
            imageStore(voxels, v, vec4(1.0));
        }
    }
}
