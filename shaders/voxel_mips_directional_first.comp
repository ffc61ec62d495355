#version 460
// Level 1 of the anisotropic pyramid from the level-0 occupancy: an
// occupied voxel has optical depth `depth` along every axis.

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
layout(set = 0, binding = 0, r8) uniform readonly image3D occupancy;
layout(set = 0, binding = 1, rgba16f) uniform writeonly image3D dst;

layout(push_constant) uniform Push {
    // The texels of dst written, min <= p < max: the whole level, or the
    // cells over voxels a moved object changed (src/voxel/region.rs).
    uvec4 box_min;
    uvec4 box_max;
    vec4 params;  // x: optical depth of an occupied voxel
} pc;

vec3 child_depth(ivec3 c) {
    return imageLoad(occupancy, c).r > 0.0 ? vec3(pc.params.x) : vec3(0.0);
}

#include "voxel_directional.glsl"

void main() {
    ivec3 p = ivec3(gl_GlobalInvocationID + pc.box_min.xyz);
    if (any(greaterThanEqual(p, ivec3(pc.box_max.xyz)))) return;
    imageStore(dst, p, directional_parent(p, 2.0));
}
