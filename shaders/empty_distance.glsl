// `empty_distance` (included by empty_distance{,_anisotropic,_axis}.comp):
// per cell of pyramid level DISTANCE_LEVEL, the Chebyshev (L∞) distance in
// cells to the nearest occupied cell, capped at DISTANCE_CAP: every cell
// nearer than that is empty, so the light cones may jump across the cube
// of them (cone_trace.glsl, `distance_exit`). The distance is separable,
// min over (y, z) of max(|Δy|, |Δz|, min over x of |Δx|), so the pass runs
// three steps, one per axis, each the min over offsets d < DISTANCE_CAP
// along its axis of max(d, the distance so far d cells away) (the capped
// result is exact: min(cap, true distance)). The CPU twin is
// src/occlusion/twin.rs, `VoxelPyramid::empty_distance`.
//
// An invocation walks one whole line along the step's axis and keeps the
// window of 2·DISTANCE_CAP − 1 cells around the current one (the farthest
// a search looks) in registers, so each cell is fetched once instead of up
// to 2·DISTANCE_CAP − 1 times: 5× faster on lavapipe than a search per cell
// (docs/cone_costs.md, "Distance jumps"). The window is indexed only by
// constants, in loops of constant length, so it needs no memory.
layout(local_size_x = 8, local_size_y = 8) in;

#if FROM_PYRAMID
// The first step, along x, from the pyramid: isotropic, the voxel image
// (level DISTANCE_LEVEL is its mip); anisotropic, the directional image
// (its mip DISTANCE_LEVEL − 1). That level's zeros are exact (src/shader_constants.rs).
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
const int MIP = int(DISTANCE_LEVEL);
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

// The cell at `along` on the step's axis, `across` its other two coordinates.
ivec3 cell_on_line(int along, ivec2 across) {
    switch (pc.mode.x) {
    case 0u: return ivec3(along, across);
    case 1u: return ivec3(across.x, along, across.y);
    default: return ivec3(across, along);
    }
}

const int APRON = int(DISTANCE_CAP) - 1;
const int WINDOW = 2 * APRON + 1;

// The cell `along` the step's axis on the line through `across` (the two
// other coordinates, in x, y, z order); DISTANCE_CAP (nothing occupied
// within reach) outside the grid.
uint known_on_line(int along, ivec2 across, int r) {
    if (along < 0 || along >= r) return DISTANCE_CAP;
    return known(cell_on_line(along, across));
}

void main() {
    int r = imageSize(distance).x;
    ivec2 across = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(across, ivec2(r)))) return;
    // window[APRON + d]: the cell d along from the current one.
    uint window[WINDOW];
    for (int k = 0; k < WINDOW; ++k) window[k] = known_on_line(k - APRON, across, r);
    for (int along = 0; along < r; ++along) {
        // No early exit: once d reaches the best, max(d, ·) cannot lower it.
        uint best = window[APRON];
        for (int d = 1; d <= APRON; ++d) {
            best = min(best, max(uint(d), min(window[APRON - d], window[APRON + d])));
        }
        imageStore(distance, cell_on_line(along, across), uvec4(best));
        for (int k = 0; k + 1 < WINDOW; ++k) window[k] = window[k + 1];
        window[WINDOW - 1] = known_on_line(along + APRON + 1, across, r);
    }
}
