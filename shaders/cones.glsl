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
// The table is a fixed-size uniform array to match. (One traversal filling
// an array of N per-sector sums was tried: on the same driver it lost ~4e-4
// of the energy, so each prefilter invocation integrates one sector.)
layout(std140, set = 0, binding = CONES_BINDING) uniform Cones {
    Cone cones[MAX_CONES];
    // Unit normal of the bisector plane between cones i and j, (a_i − a_j)/|a_i − a_j|,
    // at [i·MAX_CONES + j]: tabulated so the block test needs no sqrt.
    vec4 bisectors[MAX_CONES * MAX_CONES];
};

#endif
