#version 460
// `--debug-view voxels`: ray-march one level of the voxel pyramid (3D DDA,
// Amanatides & Woo) and shade the first occupied voxel by the face it was
// entered through, brightness by its coverage (the anisotropic pyramid's
// levels: the opacity across the cell along their most opaque axis; R8
// levels read 0 in G and B).

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0) uniform sampler3D voxels;
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D hdr;

layout(push_constant) uniform Push {
    mat4 inv_view_proj;
    vec4 eye;     // xyz; w: 0 for coverage levels, else the cell side (voxels)
                  // of an extinction level of the anisotropic pyramid
    vec4 grid;    // origin xyz, voxel size (level 0)
    uvec4 size;   // width, height, mip of the bound image, its mip-0 resolution
} pc;

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.size.x || p.y >= pc.size.y) return;
    vec2 ndc = vec2((float(p.x) + 0.5) / float(pc.size.x) * 2.0 - 1.0, 1.0 - (float(p.y) + 0.5) / float(pc.size.y) * 2.0);
    vec4 far_point = pc.inv_view_proj * vec4(ndc, 1.0, 1.0);
    vec3 dir = normalize(far_point.xyz / far_point.w - pc.eye.xyz);
    int level = int(pc.size.z);
    float cell = pc.grid.w * float(1 << level);
    int r = max(int(pc.size.w) >> level, 1);
    vec3 o = (pc.eye.xyz - pc.grid.xyz) / cell;
    // Slab test against the grid [0, r]³.
    vec3 safe = mix(vec3(1e-12) * sign(dir + 1e-30), dir, greaterThan(abs(dir), vec3(1e-12)));
    vec3 inv = 1.0 / safe;
    vec3 t0 = (vec3(0.0) - o) * inv, t1 = (vec3(float(r)) - o) * inv;
    vec3 tmin = min(t0, t1), tmax = max(t0, t1);
    float enter = max(max(tmin.x, tmin.y), max(tmin.z, 0.0));
    float leave = min(min(tmax.x, tmax.y), tmax.z);
    vec4 colour = vec4(0.02, 0.02, 0.03, 0.0);
    if (enter < leave) {
        vec3 pos = o + dir * (enter + 1e-4);
        ivec3 c = clamp(ivec3(floor(pos)), ivec3(0), ivec3(r - 1));
        ivec3 step_dir = ivec3(sign(dir));
        vec3 next = (vec3(c) + max(vec3(step_dir), vec3(0.0)) - o) * inv;
        vec3 delta = abs(inv);
        // The face entered through: the largest of the entry distances.
        int face = tmin.x >= tmin.y && tmin.x >= tmin.z ? 0 : (tmin.y >= tmin.z ? 1 : 2);
        for (int i = 0; i < 3 * r + 3; ++i) {
            vec3 t = texelFetch(voxels, c, level).rgb;
            float v = max(t.r, max(t.g, t.b));
            // Extinction per voxel → opacity across the cell.
            if (pc.eye.w > 0.0) v = 1.0 - exp(-v * pc.eye.w);
            if (v > 0.0) {
                vec3 n = vec3(0.0);
                n[face] = -float(step_dir[face]);
                float light = 0.12 + 0.5 * max(dot(n, normalize(vec3(0.4, 0.8, 0.45))), 0.0);
                vec3 tint = mix(vec3(0.9, 0.35, 0.2), vec3(0.95, 0.95, 0.9), v);
                colour = vec4(tint * light, 1.0);
                break;
            }
            if (next.x < next.y && next.x < next.z) { c.x += step_dir.x; next.x += delta.x; face = 0; }
            else if (next.y < next.z) { c.y += step_dir.y; next.y += delta.y; face = 1; }
            else { c.z += step_dir.z; next.z += delta.z; face = 2; }
            if (any(lessThan(c, ivec3(0))) || any(greaterThanEqual(c, ivec3(r)))) break;
        }
    }
    imageStore(hdr, ivec2(p), colour);
}
