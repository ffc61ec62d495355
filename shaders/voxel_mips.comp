#version 460
// One mip level: each voxel is the rounded average of its 2×2×2 children as
// unorm8 integers, (Σ + 4) / 8 — exactly `voxel::reference::mip_down`.

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
layout(set = 0, binding = 0, r8) uniform readonly image3D src;
layout(set = 0, binding = 1, r8) uniform writeonly image3D dst;

layout(push_constant) uniform Push {
    // The texels of dst written, min <= p < max: the whole level, or the
    // cells over voxels a moved object changed (src/voxel/region.rs).
    uvec4 box_min;
    uvec4 box_max;
} pc;

void main() {
    ivec3 p = ivec3(gl_GlobalInvocationID + pc.box_min.xyz);
    if (any(greaterThanEqual(p, ivec3(pc.box_max.xyz)))) return;
    uint sum = 0u;
    for (int i = 0; i < 8; ++i) {
        ivec3 c = 2 * p + ivec3(i & 1, (i >> 1) & 1, (i >> 2) & 1);
        sum += uint(round(imageLoad(src, c).r * 255.0));
    }
    imageStore(dst, p, vec4(float((sum + 4u) / 8u) / 255.0));
}
