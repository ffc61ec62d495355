#version 460
// G-buffer: world-space normal and albedo per pixel, depth for the resolve.

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;

struct Instance {
    mat4 model;
    mat4 normal_matrix; // inverse transpose of model (upper 3x3 used)
    vec4 base_color;
};
layout(std430, set = 0, binding = 0) readonly buffer Instances { Instance instances[]; };

layout(push_constant) uniform Push {
    mat4 view_proj;
    vec4 eye;
    uvec4 instance; // x = instance index
} pc;

layout(location = 0) out vec3 v_normal;
layout(location = 1) out vec3 v_world;
layout(location = 2) flat out vec4 v_albedo;

void main() {
    Instance inst = instances[pc.instance.x];
    vec4 world = inst.model * vec4(in_position, 1.0);
    v_world = world.xyz;
    v_normal = mat3(inst.normal_matrix) * in_normal;
    v_albedo = inst.base_color;
    gl_Position = pc.view_proj * world;
}
