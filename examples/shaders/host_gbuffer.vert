#version 460
layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in mat4 in_model;          // per instance, locations 2..5
layout(location = 6) in mat4 in_normal_matrix;  // inverse transpose of the model, 6..9
layout(location = 10) in vec4 in_base_color;

layout(push_constant) uniform Push {
    mat4 view_proj;
    vec4 eye;
} pc;

layout(location = 0) out vec3 v_normal;
layout(location = 1) out vec3 v_world;
layout(location = 2) flat out vec4 v_albedo;

void main() {
    vec4 world = in_model * vec4(in_position, 1.0);
    v_world = world.xyz;
    v_normal = mat3(in_normal_matrix) * in_normal;
    v_albedo = in_base_color;
    gl_Position = pc.view_proj * world;
}
