#version 460
layout(push_constant) uniform Push {
    mat4 view_proj;
    vec4 eye;
    uvec4 encoding; // x = 1: the normal's octahedral map in rg (else xyz in rgb)
} pc;

layout(location = 0) in vec3 v_normal;
layout(location = 1) in vec3 v_world;
layout(location = 2) flat in vec4 v_albedo;

layout(location = 0) out vec4 out_normal;
layout(location = 1) out vec4 out_albedo;
layout(location = 2) out vec4 out_position;

void main() {
    float len = length(v_normal);
    // A degenerate interpolated normal gets dirocc's fallback, not a NaN.
    vec3 n = len > 1e-12 ? v_normal / len : vec3(0.0, 1.0, 0.0);
    // The side the camera sees is the triangle's, not the interpolated
    // normal's: at a smooth mesh's silhouette the interpolated normal can
    // face away from a triangle seen from the front, and flipping it there
    // pointed it into the mesh, whose own voxels then darkened the rim
    // (AO 0.32 on a lone sphere; hard case "a sun at the pole, rendered").
    // The face normal, oriented like the mesh's, decides; edge-on faces
    // (no usable derivative) keep the old rule.
    vec3 face = cross(dFdx(v_world), dFdy(v_world));
    face = dot(face, n) < 0.0 ? -face : face;
    float seen = dot(face, pc.eye.xyz - v_world);
    if (seen < 0.0 || (seen == 0.0 && dot(n, pc.eye.xyz - v_world) < 0.0)) {
        n = -n;
    }
    if (pc.encoding.x == 1u) {
        // Octahedral (Cigolle et al. 2014): n / |n|₁, the lower half folded out.
        vec3 o = n / (abs(n.x) + abs(n.y) + abs(n.z));
        vec2 s = vec2(o.x >= 0.0 ? 1.0 : -1.0, o.y >= 0.0 ? 1.0 : -1.0);
        vec2 e = o.z >= 0.0 ? o.xy : (1.0 - abs(o.yx)) * s;
        out_normal = vec4(e, 0.0, 1.0);
    } else {
        out_normal = vec4(n, 1.0);
    }
    out_albedo = v_albedo;
    out_position = vec4(v_world, 1.0);
}
