// The cone table (`ConeTable` in src/passes/env_sectors.rs): the K cones of
// the layout and their sectors, shared by the sector prefilter and the cone
// tracer. The includer defines CONES_BINDING.
#ifndef DIROCC_CONES_GLSL
#define DIROCC_CONES_GLSL

struct Cone {
    vec4 axis;    // local frame (z = normal); w: cosine weight of its cell
    vec4 shape;   // x: tan(half-angle)
    uvec4 sector; // x: sector index
};
// Cone loops run to this constant bound and test j < K inside: with the
// push constant K as the bound, inside per-lane branches, llvmpipe (Mesa
// 22.3) loses contributions (tests/sectors.rs fails by ~10 % even for N = 1).
// The table is a fixed-size uniform array to match. (The sector prefilter
// once kept its N sums in a per-invocation array; on the same driver that
// lost ~4e-4 of the energy. It now keeps them in shared memory, one slot
// per lane and sector: sectors.glsl.)
layout(std140, set = 0, binding = CONES_BINDING) uniform Cones {
    Cone cones[MAX_CONES];
};

#endif
