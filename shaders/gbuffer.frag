#version 460

layout(push_constant) uniform Push {
    mat4 view_proj;
    vec4 eye;
    uvec4 instance;
} pc;

layout(location = 0) in vec3 v_normal;
layout(location = 1) in vec3 v_world;
layout(location = 2) flat in vec4 v_albedo;

layout(location = 0) out vec4 out_normal; // xyz world normal, w = 1 on geometry
layout(location = 1) out vec4 out_albedo;
layout(location = 2) out vec4 out_position; // xyz world, w = 1 on geometry

void main() {
    vec3 n = v_normal;
    float len = length(n);
    // Degenerate interpolated normals would poison every later lookup.
    n = len > 1e-12 ? n / len : vec3(0.0, 1.0, 0.0);
    // Surfaces are shaded on the side the camera sees: thin walls and ground
    // planes are two-sided, and a camera inside a closed box sees inner faces.
    if (dot(n, pc.eye.xyz - v_world) < 0.0) {
        n = -n;
    }
    out_normal = vec4(n, 1.0);
    out_albedo = v_albedo;
    out_position = vec4(v_world, 1.0);
}
