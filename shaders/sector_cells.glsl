// The candidate-cone table of src/hemisphere/sector_cells.rs (the Rust
// builds it in f64 and tests it): per cell of an octahedral map of the
// upper local hemisphere, every cone that can be nearest in the cell. Valid
// for local z ≥ 0 only. The includer defines SECTOR_CELLS_BINDING.
#ifndef DIROCC_SECTOR_CELLS_GLSL
#define DIROCC_SECTOR_CELLS_GLSL

// x, y: up to eight candidate cones as bytes (the first repeated in unused
// ones), z: how many, w: 0.
layout(std430, set = 0, binding = SECTOR_CELLS_BINDING) readonly buffer SectorCellTable { uvec4 sector_cells[]; };

// As `cell_of` in Rust: s = u+v, t = u−v with u, v = x, y over |x|+|y|+|z|.
uvec4 sector_cell(vec3 local) {
    float l1 = abs(local.x) + abs(local.y) + abs(local.z);
    vec2 uv = local.xy / l1;
    vec2 st = vec2(uv.x + uv.y, uv.x - uv.y);
    ivec2 cell = clamp(ivec2(floor((st + 1.0) * 0.5 * float(SECTOR_CELLS))), ivec2(0), ivec2(int(SECTOR_CELLS) - 1));
    return sector_cells[cell.y * int(SECTOR_CELLS) + cell.x];
}

#endif
