//! dirocc: directional occlusion via multi-irradiance mapping, on raw Vulkan.
//!
//! Layers, from the bottom: `gpu` (every Vulkan call and all `unsafe`),
//! `graph` (the frame graph: declarations, compilation to barriers, execution),
//! `passes` (one module per pass, each with its shader in `shaders/`),
//! `renderer` (builds the frame graph a scene calls for), and the front ends
//! (`cli`, `profile`, `output`).

pub mod accuracy;
pub mod camera;
pub mod cli;
pub mod env;
pub mod error;
pub mod gpu;
pub mod graph;
pub mod hemisphere;
pub mod npy;
pub mod occlusion;
pub mod output;
pub mod passes;
pub mod prefilter_cmd;
pub mod profile;
pub mod reference;
pub mod reference_cmd;
pub mod renderer;
pub mod scene;
pub mod scene_gpu;
pub mod shader_compile;
pub mod shaders;
pub mod voxel;

pub use error::{Error, Result};
