// The layout of the environment's prefilter tables, shared by the
// prefilters that read them (irradiance_integrate.glsl, sectors.glsl) and
// light_extract, which writes a residual's (mirrored in
// src/passes/env_tables.rs).

struct Block {
    vec4 d_r;  // xyz: Σ L_r dω l over the block's texels
    vec4 d_g;
    vec4 d_b;
    vec4 cone; // xyz: unit axis, w: sin of the angle that covers every texel centre
};

// Two levels: coarse blocks of COARSE² texels, each made of (COARSE/FINE)²
// fine blocks of FINE² texels; the table holds every coarse block, then
// every fine one, row-major.

// Row prefix sums, read by the sector prefilter (sectors.glsl), in two
// tables of the same layout: per row y and texel boundary x in 0..=width,
// entry (y·(width+1) + x)·ROW_ENTRY holds the sums over the row's texels
// before x of L dω, L dω sin φ and L dω cos φ (rgb each), nine f32s. The
// high table holds their f32 roundings, the low table what those round
// away: a sum is high + low, so a run's sum, a difference of two entries,
// keeps f32 precision even beside a bright sun in the same row. (Two
// tables, so that each fits one storage binding for larger maps: README,
// `--env`.) Entry x = 0 holds no sums (they are zero); its first low float
// is 1 where the row needs its low parts read, its texels spanning more
// than ROW_SPAN in some channel, else 0.

// The first float of entry x of row y in a table of a `width`-wide map.
uint row_entry(uint y, uint x, uint width) {
    return (y * (width + 1u) + x) * ROW_ENTRY;
}

// Texel-centre direction from the angle table: rows[y] = (cos θ, sin θ,
// dω of the row, 0), cols[x] = (sin φ, cos φ, 0, 0); as uv_to_dir.
vec3 angle_dir(vec4 row, vec2 col) {
    return vec3(row.y * col.x, row.x, -row.y * col.y);
}
