// One parent of the anisotropic pyramid from its 2×2×2 children
// (src/voxel/directional.rs, the CPU twin): per axis, the four columns
// along it multiply their two children's transmittances (front-to-back
// composition), the parent's transmittance is their mean, and what is
// stored is its optical depth per level-0 voxel, −ln T̄ / cell, capped at
// MAX_OPTICAL_DEPTH across the cell.
// The including shader defines `vec3 child_depth(ivec3 c)`: the child's
// optical depth across its cell along x, y and z.
#ifndef DIROCC_VOXEL_DIRECTIONAL_GLSL
#define DIROCC_VOXEL_DIRECTIONAL_GLSL

// `cell`: the parent's side in level-0 voxels.
vec4 directional_parent(ivec3 p, float cell) {
    // Child k = x + 2y + 4z of the block at 2p.
    vec3 c[8];
    for (int k = 0; k < 8; ++k) {
        c[k] = child_depth(2 * p + ivec3(k & 1, (k >> 1) & 1, k >> 2));
    }
    vec3 t = vec3(0.0);
    for (int i = 0; i < 4; ++i) {
        int u = i & 1, v = i >> 1;
        t.x += exp(-c[2 * u + 4 * v].x - c[1 + 2 * u + 4 * v].x);
        t.y += exp(-c[u + 4 * v].y - c[u + 2 + 4 * v].y);
        t.z += exp(-c[u + 2 * v].z - c[u + 2 * v + 4].z);
    }
    float cap = float(MAX_OPTICAL_DEPTH);
    vec3 depth = min(-log(max(0.25 * t, vec3(exp(-cap)))), vec3(cap));
    return vec4(depth / cell, 0.0);
}

#endif
