//! One module per pass, each with its shader(s) in `shaders/`. A pass owns
//! its pipelines and adds itself to a frame graph with the resources it
//! reads and writes; it never issues barriers.

pub mod cone_trace;
pub mod env_irradiance;
pub mod env_sectors;
pub mod env_tables;
pub mod gbuffer;
pub mod gbuffer_downsample;
pub mod light_extract;
pub mod position_from_depth;
pub mod probe;
pub mod readback;
pub mod resolve;
pub mod tables;
pub mod tonemap;
pub mod upsample;
pub mod voxel_debug;
pub mod voxel_mips;
pub mod voxelize;

/// Bytes of a `#[repr(C)]` push-constant block.
pub fn push_bytes<T: bytemuck::Pod>(value: &T) -> Vec<u8> {
    bytemuck::bytes_of(value).to_vec()
}
