#version 460
// Per triangle: pick the dominant axis of its normal, project onto the
// other two (an R×R viewport, one pixel per voxel column), and hand the
// fragment shader what it needs to find the column's voxels. Emulated
// conservative raster (Hasselgren et al., GPU Gems 2 ch. 42): push every
// edge out by the pixel's half diagonal in the edge's normal direction; the
// fragment shader clips against the triangle's bounding box and edges.
#include "voxel_common.glsl"

layout(triangles) in;
layout(triangle_strip, max_vertices = 4) out;

layout(location = 0) in vec3 v_voxel[];

layout(location = 0) flat out vec4 g_edge0;   // unit outward normal xy, offset, margin
layout(location = 1) flat out vec4 g_edge1;
layout(location = 2) flat out vec4 g_edge2;
layout(location = 3) flat out vec4 g_aabb;    // projected bounds (min xy, max xy)
layout(location = 4) flat out vec4 g_plane;   // z0, dz/dx, dz/dy at (x0, y0) = vertex 0; w: z margin
layout(location = 5) flat out vec4 g_origin;  // x0, y0, z min, z max
layout(location = 6) flat out uint g_axis;    // 0: x dominant, 1: y, 2: z; +4: sliver mode; +8: normal along −axis

void emit(vec2 p) {
    gl_Position = vec4(p / float(pc.params.x) * 2.0 - 1.0, 0.5, 1.0);
    EmitVertex();
}

void main() {
    vec3 a = v_voxel[0], b = v_voxel[1], c = v_voxel[2];
    // A triangle wholly outside the voxels this draw may write (the grid,
    // or a box a moved object changed) emits nothing; the voxels it touches
    // lie within a voxel of its bounds.
    vec3 tlo = min(min(a, b), c), thi = max(max(a, b), c);
    if (any(lessThan(thi, vec3(pc.clip_min.xyz) - 1.0)) || any(greaterThan(tlo, vec3(pc.clip_max.xyz) + 1.0))) return;
    vec3 n = cross(b - a, c - a);
    float l2 = max(max(dot(b - a, b - a), dot(c - b, c - b)), dot(a - c, a - c));
    float rel = length(n) / max(l2, 1e-30);
    // Zero-area triangles are skipped by both voxelizers (DEGENERATE_REL_AREA).
    // The GPU's threshold sits below the CPU's so that it never skips more.
    if (!(rel > 0.5e-7)) return;
    vec3 an = abs(n);
    uint axis = an.x >= an.y && an.x >= an.z ? 0u : (an.y >= an.z ? 1u : 2u);
    vec3 p[3] = vec3[3](swizzle(a, axis), swizzle(b, axis), swizzle(c, axis));
    // Orient counter-clockwise in the projection so edge normals point out.
    float area2 = (p[1].x - p[0].x) * (p[2].y - p[0].y) - (p[1].y - p[0].y) * (p[2].x - p[0].x);
    if (area2 < 0.0) { vec3 t = p[1]; p[1] = p[2]; p[2] = t; area2 = -area2; }

    vec2 lo = min(min(p[0].xy, p[1].xy), p[2].xy);
    vec2 hi = max(max(p[0].xy, p[1].xy), p[2].xy);
    g_aabb = vec4(lo, hi);
    vec4 edges[3];
    for (int i = 0; i < 3; ++i) {
        vec2 e = p[(i + 1) % 3].xy - p[i].xy;
        vec2 en = normalize(vec2(e.y, -e.x));
        // Points q inside satisfy dot(en, q) <= offset.
        edges[i] = vec4(en, dot(en, p[i].xy), XY_MARGIN);
    }
    g_edge0 = edges[0]; g_edge1 = edges[1]; g_edge2 = edges[2];

    // Plane of the triangle over the projection: z = z0 + dzdx (x − x0) + dzdy (y − y0).
    vec3 np = swizzle(n, axis);
    float longest = sqrt(l2);
    // f32 error of the normal grows as the triangle thins; widen the z range
    // accordingly, and for extreme slivers use the whole z extent.
    float z_margin = Z_MARGIN + 4.0 * 6e-8 / rel * longest;
    bool sliver = z_margin > 2.0;
    g_plane = vec4(p[0].z, -np.x / np.z, -np.y / np.z, z_margin);
    g_origin = vec4(p[0].xy, min(min(p[0].z, p[1].z), p[2].z), max(max(p[0].z, p[1].z), p[2].z));
    g_axis = axis + (sliver ? 4u : 0u) + (np.z < 0.0 ? 8u : 0u);

    if (pc.params.z == 0u) {
        // Hardware conservative rasterization covers every touched pixel.
        for (int i = 0; i < 3; ++i) emit(p[i].xy);
        EndPrimitive();
        return;
    }
    // Emulated: offset each edge by the pixel square's support along its normal.
    vec3 lines[3];
    for (int i = 0; i < 3; ++i) {
        vec2 en = edges[i].xy;
        float grow = 0.5 * (abs(en.x) + abs(en.y)) + RASTER_MARGIN;
        lines[i] = vec3(en, edges[i].z + grow);
    }
    vec2 q[3];
    bool ok = true;
    for (int i = 0; i < 3; ++i) {
        // Vertex i lies on edges i−1 and i: intersect the two offset lines.
        vec3 l0 = lines[(i + 2) % 3], l1 = lines[i];
        float det = l0.x * l1.y - l0.y * l1.x;
        q[i] = vec2(l0.z * l1.y - l0.y * l1.z, l0.x * l1.z - l0.z * l1.x) / det;
        ok = ok && abs(det) > 1e-6 && all(lessThan(abs(q[i]), vec2(1e7)));
    }
    vec2 blo = lo - vec2(0.5 + RASTER_MARGIN), bhi = hi + vec2(0.5 + RASTER_MARGIN);
    float tri_area = abs((q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[1].y - q[0].y) * (q[2].x - q[0].x)) * 0.5;
    float box_area = (bhi.x - blo.x) * (bhi.y - blo.y);
    if (ok && tri_area < box_area) {
        for (int i = 0; i < 3; ++i) emit(q[i]);
    } else {
        // Sharp or near-degenerate projections: the expanded box is smaller
        // and always conservative.
        emit(blo); emit(vec2(bhi.x, blo.y)); emit(vec2(blo.x, bhi.y)); emit(bhi);
    }
    EndPrimitive();
}
