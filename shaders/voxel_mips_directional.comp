#version 460
// One level of the anisotropic pyramid from the one below it.

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
layout(set = 0, binding = 0, rgba16f) uniform readonly image3D src;
layout(set = 0, binding = 1, rgba16f) uniform writeonly image3D dst;

layout(push_constant) uniform Push {
    // The texels of dst written, min <= p < max: the whole level, or the
    // cells over voxels a moved object changed (src/voxel/region.rs).
    uvec4 box_min;
    uvec4 box_max;
    vec4 params;  // x: side of a child cell in level-0 voxels
} pc;

vec3 child_depth(ivec3 c) {
    return imageLoad(src, c).rgb * pc.params.x;
}

#include "voxel_directional.glsl"

void main() {
    ivec3 p = ivec3(gl_GlobalInvocationID + pc.box_min.xyz);
    if (any(greaterThanEqual(p, ivec3(pc.box_max.xyz)))) return;
    imageStore(dst, p, directional_parent(p, 2.0 * pc.params.x));
}
