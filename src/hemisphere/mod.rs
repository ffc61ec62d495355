//! The hemisphere around a normal: the tangent frame that cones and sectors
//! live in (design.md §3). The GLSL twin is `shaders/frame.glsl`; both must
//! stay the same formula (tests/frame.rs compares them on the GPU).

pub mod cones;
pub mod frame;
pub mod sector_borders;
pub mod sector_cells;
mod spread;
pub mod twin;

pub use cones::{nearest_cone, ConeSet, SectorLayout};
pub use frame::{tangent_frame, Frame, FRAME_EPS};
pub use sector_borders::{sector_borders, SectorBorder};
pub use sector_cells::SectorCells;
pub use spread::spread_normals;
