#version 460
// Classic irradiance map E(n), lat-long, one invocation per map texel.
#include "irradiance_integrate.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 3, rgba32f) uniform writeonly image2D irradiance_map;

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= pc.map.x || p.y >= pc.map.y) return;
    vec3 n = map_direction(prefiltered_dir(p, pc.map.xy));
    imageStore(irradiance_map, ivec2(p), vec4(integrate_irradiance(n), 1.0));
}
