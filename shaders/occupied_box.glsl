// `occupied_box` (included by occupied_box{,_anisotropic}.comp, which set
// ANISOTROPIC), after the pyramid changed, when lights are traced: one
// workgroup finds the box of the nonzero cells of pyramid level
// OCCUPIED_LEVEL, which holds every occupied level-0 voxel (that level's
// zeros are exact in both pyramids: src/shader_constants.rs). The light cones stop
// once they leave it for good (cone_trace.glsl, `leaves_occupied`).
layout(local_size_x = 256) in;

// Isotropic: the voxel image (level OCCUPIED_LEVEL is its mip);
// anisotropic: the directional image (its mip OCCUPIED_LEVEL − 1).
layout(set = 0, binding = 0) uniform sampler3D pyramid;
// In level-0 voxel units, texel 0: the box's low corner, texel 1: its high
// one; with no occupied cell an inverted box (±1e30), which every light
// cone has left at once.
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D box;

shared uint lo[3];
shared uint hi[3];

void main() {
    uint lane = gl_LocalInvocationID.x;
#if ANISOTROPIC
    const int mip = int(OCCUPIED_LEVEL);
#else
    const int mip = int(OCCUPIED_LEVEL);
#endif
    uint r = uint(textureSize(pyramid, mip).x);
    if (lane < 3u) {
        lo[lane] = 0xffffffffu;
        hi[lane] = 0u;
    }
    barrier();
    uvec3 l = uvec3(0xffffffffu), h = uvec3(0u);
    for (uint i = lane; i < r * r * r; i += gl_WorkGroupSize.x) {
        uvec3 c = uvec3(i % r, (i / r) % r, i / (r * r));
        vec4 v = texelFetch(pyramid, ivec3(c), mip);
        // Extinctions and coverage are never negative: a zero sum is an empty cell.
        if (v.r + v.g + v.b != 0.0) {
            l = min(l, c);
            h = max(h, c);
        }
    }
    for (uint k = 0u; k < 3u; ++k) {
        atomicMin(lo[k], l[k]);
        atomicMax(hi[k], h[k]);
    }
    barrier();
    if (lane == 0u) {
        uvec3 low = uvec3(lo[0], lo[1], lo[2]), high = uvec3(hi[0], hi[1], hi[2]);
        float cell = exp2(float(OCCUPIED_LEVEL));
        bool none = any(greaterThan(low, high));
        imageStore(box, ivec2(0, 0), vec4(none ? vec3(1e30) : vec3(low) * cell, 0.0));
        imageStore(box, ivec2(1, 0), vec4(none ? vec3(-1e30) : vec3(high + 1u) * cell, 0.0));
    }
}
