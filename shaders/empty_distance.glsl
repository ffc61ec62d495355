// `empty_distance` (included by empty_distance{,_anisotropic,_axis}.comp):
// per cell of pyramid level DISTANCE_LEVEL, the Chebyshev (L∞) distance in
// cells to the nearest occupied cell, capped at DISTANCE_CAP: every cell
// nearer than that is empty, so the light cones may jump across the cube
// of them (cone_trace.glsl, `distance_exit`). The distance is separable,
// min over (y, z) of max(|Δy|, |Δz|, min over x of |Δx|), so the pass runs
// three steps, one per axis, each a search outward along its axis that
// ends once the offset reaches the best found (the capped result is exact:
// min(cap, true distance)). The CPU twin is
// src/occlusion/reference.rs, `VoxelPyramid::empty_distance`.
layout(local_size_x = 8, local_size_y = 8) in;

#if FROM_PYRAMID
// The first step, along x, from the pyramid: isotropic, the voxel image
// (level DISTANCE_LEVEL is its mip); anisotropic, the directional image
// (its mip DISTANCE_LEVEL − 1). That level's zeros are exact (src/shared.rs).
layout(set = 0, binding = 0) uniform sampler3D pyramid;
#else
// Later steps: the distances of the steps before.
layout(set = 0, binding = 0, r8ui) uniform readonly uimage3D before;
#endif
layout(set = 0, binding = 1, r8ui) uniform writeonly uimage3D distance;

layout(push_constant) uniform Push {
    uvec4 mode; // x: the axis this step searches (0, 1, 2)
} pc;

#if ANISOTROPIC
const int MIP = int(DISTANCE_LEVEL) - 1;
#else
const int MIP = int(DISTANCE_LEVEL);
#endif

// The distance so far at cell c: 0 where occupied, else the cap (first
// step), or the earlier steps' distance.
uint known(ivec3 c) {
#if FROM_PYRAMID
    vec4 v = texelFetch(pyramid, c, MIP);
    // Extinctions and coverage are never negative: a zero sum is an empty cell.
    return v.r + v.g + v.b != 0.0 ? 0u : DISTANCE_CAP;
#else
    return imageLoad(before, c).r;
#endif
}

void main() {
    int r = imageSize(distance).x;
    ivec3 p = ivec3(gl_GlobalInvocationID.xy, 0);
    if (any(greaterThanEqual(p.xy, ivec2(r, r * r)))) return;
    // y packs (y, z): the dispatch is 2-D.
    p = ivec3(p.x, p.y % r, p.y / r);
    ivec3 e = ivec3(equal(ivec3(pc.mode.x), ivec3(0, 1, 2)));
    int at = p[pc.mode.x];
    uint best = known(p);
    // A constant bound: the search ends once the offset reaches the best.
    for (uint d = 1u; d < DISTANCE_CAP; ++d) {
        if (d >= best) break;
        ivec3 off = int(d) * e;
        uint lo = at >= int(d) ? known(p - off) : DISTANCE_CAP;
        uint hi = at + int(d) < r ? known(p + off) : DISTANCE_CAP;
        best = min(best, max(d, min(lo, hi)));
    }
    imageStore(distance, p, uvec4(best));
}
