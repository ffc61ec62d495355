//! One module per pass, each with its shader(s) in `shaders/`. A pass owns
//! its pipelines and adds itself to a frame graph with the resources it
//! reads and writes; it never issues barriers.

pub mod cone_trace;
pub mod empty_distance;
pub mod env_irradiance;
pub mod env_sectors;
pub mod env_tables;
pub mod gbuffer;
pub mod gbuffer_conventions;
pub mod gbuffer_downsample;
pub mod light_extract;
pub mod occupied_box;
pub mod position_from_depth;
pub mod probe;
pub mod readback;
pub mod resolve;
pub mod screen;
pub mod specular_occlusion;
pub mod tables;
pub mod tonemap;
pub mod upsample;
pub mod voxel_debug;
pub mod voxel_mips;
pub mod voxelize;

/// The row stride s of `shaders/dispatch_order.glsl` for a dispatch `rows`
/// workgroups tall: workgroup row y covers row (y·s) mod rows, with
/// s ≈ 0.618·rows coprime with rows (a bijection). Computed once per pass
/// here: a gcd loop in the shader ran once per pixel (the resolve took 1.6×
/// as long with it).
pub fn scattered_row_stride(rows: u32) -> u32 {
    fn gcd(a: u32, b: u32) -> u32 {
        if b == 0 {
            a
        } else {
            gcd(b, a % b)
        }
    }
    let rows = rows.max(1);
    let mut s = ((rows as f64 * 0.618034).round() as u32).max(1);
    while gcd(s, rows) != 1 {
        s += 1;
    }
    s
}

/// Bytes of a `#[repr(C)]` push-constant block.
pub fn push_bytes<T: bytemuck::Pod>(value: &T) -> Vec<u8> {
    bytemuck::bytes_of(value).to_vec()
}

#[cfg(test)]
mod tests {
    use super::scattered_row_stride;

    #[test]
    fn the_row_stride_visits_every_row_once() {
        for rows in 1..=2048u32 {
            let s = scattered_row_stride(rows);
            let mut seen = vec![false; rows as usize];
            for y in 0..rows {
                let row = (y as u64 * s as u64 % rows as u64) as usize;
                assert!(!seen[row], "rows {rows}, stride {s}: row {row} twice");
                seen[row] = true;
            }
            // y·s in 32 bits, as the shader computes it.
            assert!((rows as u64 - 1) * s as u64 <= u32::MAX as u64, "rows {rows}: stride {s} overflows");
        }
    }
}
