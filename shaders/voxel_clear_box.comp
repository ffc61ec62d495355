#version 460
// Zeroes a box of level 0 of the voxel image and of its face coverage: the
// voxels a moved object may have changed, before they are voxelized again
// (src/voxel/region.rs).

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
layout(set = 0, binding = 0, r8) uniform writeonly image3D voxels;
layout(set = 0, binding = 1, r32ui) uniform writeonly uimage3D coverage;

layout(push_constant) uniform Push {
    uvec4 box_min;  // xyz: first voxel
    uvec4 box_max;  // xyz: one past the last
} pc;

void main() {
    uvec3 v = gl_GlobalInvocationID + pc.box_min.xyz;
    if (any(greaterThanEqual(v, pc.box_max.xyz))) return;
    imageStore(voxels, ivec3(v), vec4(0.0));
    imageStore(coverage, ivec3(v), uvec4(0u));
}
