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
//! Layers, from the bottom (docs/design.md §7; `tests/layers.rs` holds
//! every import to them): the base (`error`, `shader_constants`, `shader_source`);
//! `gpu` (every Vulkan call and all `unsafe`) beside the CPU-side model
//! (`scene`, `env`, `camera`, `hemisphere`, `voxel`, `occlusion`, each with
//! its f64 twin); `graph` (declarations, compilation to barriers,
//! execution) and `profile`; `passes` (one module per pass, each with its
//! shader in `shaders/`); `occlusion_core` (the passes a frame calls for,
//! wired into a graph); `renderer` (the command line's host of the core);
//! then, with the feature `cli`, the application support (`app`,
//! `accuracy`, `reference`, `viewer`, `hard_cases`) and `commands` (one
//! module per subcommand). These modules are public for the project's own
//! tests, examples and tools (they check every stage against its CPU twin),
//! not as a stable API: they are hidden from the documentation.

pub use camera::{Camera, View};
pub use env::EnvMap;
pub use error::{Error, Result};
pub use occlusion::{Method, TraceParams};
pub use occlusion_core::{
    CoreSettings, FrameInputs, FrameSettings, Geometry, HostDevice, HostDraw, HostGeometry, HostImage, OcclusionCore,
};
pub use passes::gbuffer_conventions::{DepthConvention, GBufferConventions, NormalEncoding};
pub use passes::resolve::OutputQuantity;
pub use profile::{FrameTiming, PassTiming};
pub use scene::Scene;

#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod accuracy;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod app;
#[doc(hidden)]
pub mod camera;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod commands;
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
#[doc(hidden)]
pub mod passes;
#[doc(hidden)]
pub mod profile;
#[doc(hidden)]
pub mod provenance;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod reference;
#[doc(hidden)]
pub mod renderer;
#[doc(hidden)]
pub mod scene;
mod scene_gpu;
#[cfg(feature = "shader-compiler")]
#[doc(hidden)]
pub mod shader_compile;
mod shader_constants;
#[doc(hidden)]
pub mod shader_source;
#[doc(hidden)]
pub mod shaders;
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod viewer;
#[doc(hidden)]
pub mod voxel;
