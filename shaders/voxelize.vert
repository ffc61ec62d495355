#version 460
// Voxelization: world position → voxel coordinates (src/voxel/mod.rs mapping).
#include "voxel_common.glsl"

layout(location = 0) in vec3 in_position;

struct Instance {
    mat4 model;
    mat4 normal_matrix;
    vec4 base_color;
};
layout(std430, set = 0, binding = 0) readonly buffer Instances { Instance instances[]; };


layout(location = 0) out vec3 v_voxel;

void main() {
    vec3 world = (instances[pc.params.y].model * vec4(in_position, 1.0)).xyz;
    v_voxel = (world - pc.grid.xyz) / pc.grid.w;
    gl_Position = vec4(0.0, 0.0, 0.5, 1.0);
}
