#version 460
// The tangent frame at arbitrary normals (tests/frame.rs): values[2i] = t, values[2i+1] = b.
#include "frame.glsl"

layout(local_size_x = 64) in;
layout(std430, set = 0, binding = 0) readonly buffer Normals { vec4 normals[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Values { vec4 values[]; };

layout(push_constant) uniform Push {
    uvec4 count;
} pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count.x) return;
    vec3 t, b;
    tangent_frame(normals[i].xyz, t, b);
    values[2u * i] = vec4(t, 0.0);
    values[2u * i + 1u] = vec4(b, 0.0);
}
