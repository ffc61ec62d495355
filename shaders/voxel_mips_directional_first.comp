#version 460
// Level 0 of the anisotropic pyramid from the voxelizer's face coverage
// (src/voxel/coverage.rs is the CPU twin). Along each axis, a voxel whose
// face the pieces inside it cover by c has transmittance 1 − c·(1 − e^−depth)
// (depth: an occupied voxel's optical depth), stored as its optical depth.
//
// Concave edges are closed first. Where two surfaces meet in a voxel at an
// inside corner (a room's walls), each covers only its part of the voxel's
// faces and rays from inside pass between the parts; so a voxel holding a
// piece facing s·a (normal along ±axis a) and one facing t·b closes both
// axes when the b-surface goes on in its neighbour towards s·a and the
// a-surface in its neighbour towards t·b: each lies in front of the other.
// An outside corner (a box's edge) has them behind each other and keeps
// its partial coverage, which is what puts a shadow's edge where the box's
// edge is.

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
layout(set = 0, binding = 0, r32ui) uniform readonly uimage3D coverage;
layout(set = 0, binding = 1, rgba16f) uniform writeonly image3D dst;

layout(push_constant) uniform Push {
    uvec4 box_min;
    uvec4 box_max;
    vec4 params;  // x: optical depth of an occupied voxel
} pc;

// The texel at p, 0 outside the grid.
uint texel_at(ivec3 p) {
    int r = imageSize(coverage).x;
    if (any(lessThan(p, ivec3(0))) || any(greaterThanEqual(p, ivec3(r)))) return 0u;
    return imageLoad(coverage, p).r;
}

void main() {
    ivec3 p = ivec3(gl_GlobalInvocationID + pc.box_min.xyz);
    if (any(greaterThanEqual(p, ivec3(pc.box_max.xyz)))) return;
    uint f = texel_at(p);
    // Most of a grid is empty: whole groups of lanes leave here (llvmpipe
    // runs a branch's sides only for lanes that take them).
    if (f == 0u) {
        imageStore(dst, p, vec4(0.0));
        return;
    }
    // The facing bits of the six neighbours, read once: n[2a + s] is the
    // neighbour towards +e_a (s = 0) or −e_a (s = 1).
    uint n[6];
    for (int a = 0; a < 3; ++a) {
        ivec3 e = ivec3(0);
        e[a] = 1;
        n[2 * a] = texel_at(p + e) >> 24;
        n[2 * a + 1] = texel_at(p - e) >> 24;
    }
    uint mine = f >> 24;
    vec3 c = min(vec3(f & 255u, (f >> 8) & 255u, (f >> 16) & 255u) / float(COVERAGE_SCALE), vec3(1.0));
    for (int a = 0; a < 3; ++a) {
        for (int b = a + 1; b < 3; ++b) {
            for (int k = 0; k < 4; ++k) {
                // Bit 2a + sa of a texel: a piece facing ±e_a (sa = 0: +).
                uint bit_a = 1u << (2 * a + (k & 1)), bit_b = 1u << (2 * b + (k >> 1));
                // The a-piece faces e_a·(±): the b-surface goes on in that neighbour, and back.
                bool inside = (mine & bit_a) != 0u && (mine & bit_b) != 0u
                           && (n[2 * a + (k & 1)] & bit_b) != 0u && (n[2 * b + (k >> 1)] & bit_a) != 0u;
                if (inside) {
                    c[a] = 1.0;
                    c[b] = 1.0;
                }
            }
        }
    }
    float depth = pc.params.x;
    vec3 t = 1.0 - c * (1.0 - exp(-depth));
    vec3 tau = min(-log(max(t, vec3(exp(-depth)))), vec3(depth));
    imageStore(dst, p, vec4(tau, 0.0));
}
