// The push block of the environment prefilters (irradiance_integrate.glsl,
// sectors.glsl and their probes; `Push` in src/passes/env_tables.rs), and
// the one place a world direction becomes a direction in the map.
#ifndef DIROCC_ENV_PUSH_GLSL
#define DIROCC_ENV_PUSH_GLSL

layout(push_constant) uniform Push {
    uvec4 env;   // width, height, coarse blocks x, coarse blocks y
    uvec4 map;   // width, height (one tile), fine blocks x, count of probe normals
    uvec4 set;   // sectors.glsl only: cones K, sectors N, borders
    // Rows of the rotation from world directions to the map's
    // (`OcclusionCore::set_environment_rotation`, transposed).
    vec4 map_from_world[3];
} pc;

vec3 map_direction(vec3 world) {
    return vec3(dot(pc.map_from_world[0].xyz, world), dot(pc.map_from_world[1].xyz, world),
                dot(pc.map_from_world[2].xyz, world));
}

#endif
