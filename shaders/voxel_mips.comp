#version 460
// One mip level: each voxel is the rounded average of its 2×2×2 children as
// unorm8 integers, (Σ + 4) / 8 — exactly `voxel::reference::mip_down`.

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
layout(set = 0, binding = 0, r8) uniform readonly image3D src;
layout(set = 0, binding = 1, r8) uniform writeonly image3D dst;

layout(push_constant) uniform Push {
    uvec4 size; // x: resolution of dst
} pc;

void main() {
    ivec3 p = ivec3(gl_GlobalInvocationID);
    if (any(greaterThanEqual(p, ivec3(pc.size.x)))) return;
    uint sum = 0u;
    for (int i = 0; i < 8; ++i) {
        ivec3 c = 2 * p + ivec3(i & 1, (i >> 1) & 1, (i >> 2) & 1);
        sum += uint(round(imageLoad(src, c).r * 255.0));
    }
    imageStore(dst, p, vec4(float((sum + 4u) / 8u) / 255.0));
}
