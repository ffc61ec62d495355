// Shared by the voxelization stages.
#ifndef DIROCC_VOXEL_COMMON_GLSL
#define DIROCC_VOXEL_COMMON_GLSL

layout(push_constant) uniform Push {
    vec4 grid;     // origin xyz, voxel size
    uvec4 params;  // resolution, instance, emulated (1) or hardware (0) conservative raster
    // The voxels this draw may write, min <= v < max: the whole grid, or a
    // box a moved object changed (src/voxel/region.rs).
    uvec4 clip_min;
    uvec4 clip_max;
} pc;

// Slack, in voxels, for f32 rounding of positions up to 512: surfaces that
// only touch a voxel face still count (closed boxes, src/voxel/mod.rs).
const float XY_MARGIN = 1e-3;
const float Z_MARGIN = 1e-3;
// Rasterizers snap vertices to a fixed-point grid (8 sub-pixel bits is
// common): the emulated expansion adds this much so that a pixel centre
// exactly on the expanded edge is still inside after snapping. The
// fragment shader's exact tests remove what it over-covers.
const float RASTER_MARGIN = 1.0 / 32.0;

// Projection for a dominant axis: the dominant axis becomes z.
vec3 swizzle(vec3 v, uint axis) {
    return axis == 0u ? v.yzx : (axis == 1u ? v.zxy : v);
}

ivec3 unswizzle(ivec3 v, uint axis) {
    return axis == 0u ? v.zxy : (axis == 1u ? v.yzx : v);
}

vec3 unswizzle(vec3 v, uint axis) {
    return axis == 0u ? v.zxy : (axis == 1u ? v.yzx : v);
}

#endif
