//! dirocc: directional occlusion via multi-irradiance mapping, on raw Vulkan.
//!
//! # The API hosts use
//!
//! The occlusion core (`OcclusionCore`) is created on a host engine's
//! Vulkan device and records its passes into the host's command buffers;
//! docs/integration.md shows the calls, the layouts and the
//! synchronization. Those types are re-exported here.
//!
//! # Everything else
//!
//! Layers, from the bottom: `gpu` (every Vulkan call and all `unsafe`),
//! `graph` (the frame graph: declarations, compilation to barriers,
//! execution), `passes` (one module per pass, each with its shader in
//! `shaders/`), `occlusion_core` (the passes a frame calls for, wired into a
//! graph), `renderer` (the CLI's host of the core) and the front ends (`cli`,
//! `profile`, `output`, the reference and the accuracy study). These modules
//! are public for the project's own tests, examples and tools (they check
//! every stage against its CPU twin), not as a stable API: they are hidden
//! from the documentation.

pub use camera::{Camera, View};
pub use env::EnvMap;
pub use error::{Error, Result};
pub use occlusion::{Method, TraceParams};
pub use occlusion_core::{
    CoreSettings, FrameInputs, Geometry, HostDevice, HostDraw, HostGeometry, HostImage, OcclusionCore,
};
pub use passes::resolve::OutputQuantity;
pub use profile::{FrameTiming, PassTiming};
pub use scene::Scene;

#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod accuracy;
#[doc(hidden)]
pub mod camera;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod cli;
#[doc(hidden)]
pub mod env;
#[doc(hidden)]
pub mod error;
#[doc(hidden)]
pub mod gpu;
#[doc(hidden)]
pub mod graph;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod hard_cases;
#[doc(hidden)]
pub mod hemisphere;
#[doc(hidden)]
pub mod npy;
#[doc(hidden)]
pub mod occlusion;
pub mod occlusion_core;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod output;
#[doc(hidden)]
pub mod passes;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod prefilter_cmd;
#[doc(hidden)]
pub mod profile;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod profile_diff;
#[doc(hidden)]
pub mod provenance;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod reference;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod reference_cmd;
#[doc(hidden)]
pub mod renderer;
#[doc(hidden)]
pub mod scene;
mod scene_gpu;
#[doc(hidden)]
pub mod sector_cache;
#[cfg(feature = "shader-compiler")]
#[doc(hidden)]
pub mod shader_compile;
#[doc(hidden)]
pub mod shader_source;
#[doc(hidden)]
pub mod shaders;
mod shared;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod trace;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod viewer;
#[doc(hidden)]
pub mod voxel;
