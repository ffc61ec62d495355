#version 460
// One level of the anisotropic pyramid from the one below it.

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
layout(set = 0, binding = 0, rgba16f) uniform readonly image3D src;
layout(set = 0, binding = 1, rgba16f) uniform writeonly image3D dst;

layout(push_constant) uniform Push {
    uvec4 size;   // x: resolution of dst
    vec4 params;  // x: side of a child cell in level-0 voxels
} pc;

vec3 child_depth(ivec3 c) {
    return imageLoad(src, c).rgb * pc.params.x;
}

#include "voxel_directional.glsl"

void main() {
    ivec3 p = ivec3(gl_GlobalInvocationID);
    if (any(greaterThanEqual(p, ivec3(pc.size.x)))) return;
    imageStore(dst, p, directional_parent(p, 2.0 * pc.params.x));
}
