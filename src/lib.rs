#![warn(missing_docs)]
//! dirocc: directional occlusion via multi-irradiance mapping, on raw Vulkan.
//!
//! # The API hosts use
//!
//! The occlusion core (`OcclusionCore`) is created on a host engine's
//! Vulkan device and records its passes into the host's command buffers;
//! docs/integration.md shows the calls, the layouts and the
//! synchronization. Every type a host names is re-exported here, at the
//! crate root; `examples/engine_integration.rs` is a host that uses nothing
//! else.
//!
//! A minimal host, given its device and G-buffer (compiled, not run):
//!
//! ```no_run
//! use ash::vk;
//! use dirocc::{
//!     CoreSettings, EnvMap, FrameInputs, FrameSettings, GBufferConventions, Geometry, HostDevice, HostImage,
//!     OcclusionCore, OutputQuantity, Scene, View,
//! };
//!
//! /// One frame of occlusion on the host's device: `cmd` is recording,
//! /// outside rendering, after the G-buffer pass that drew `depth` and
//! /// `normal` with `view`; the core writes E/π into `output` (RGBA32F,
//! /// STORAGE usage).
//! fn occlusion_frame(
//!     device: HostDevice,
//!     cmd: vk::CommandBuffer,
//!     [depth, normal, output]: [HostImage; 3],
//!     view: View,
//! ) -> dirocc::Result<()> {
//!     let scene = Scene::default_scene();
//!     let sky = EnvMap::from_rgb("grey sky", 8, 4, &[[0.5; 3]; 32])?;
//!     let settings = CoreSettings { frames_in_flight: 2, ..Default::default() };
//!     let mut core = OcclusionCore::new(device, Geometry::Scene(&scene), &sky, settings)?;
//!     let inputs = FrameInputs {
//!         view,
//!         depth,
//!         normal,
//!         conventions: GBufferConventions::default(),
//!         position: None, // reconstructed from depth
//!         albedo: None,
//!         output,
//!         render_size: None, // the output's extent; dynamic resolution: Some(corner)
//!         settings: FrameSettings { output_quantity: OutputQuantity::Irradiance, ..Default::default() },
//!         visibility: None, // or an image of core.visibility_tiles() tiles: AO, bent normal, V_i, V_l
//!         ao_bent: None,    // or an image of the render size: AO and the bent normal alone
//!         specular: None,   // or Some(SpecularOutput): a GGX lobe's visibility per pixel
//!         host_shades_lights: false,
//!     };
//!     core.record(cmd, 0, &inputs)?;
//!     // The host submits `cmd`. If it drops it instead: `core.discard(0)?`.
//!     // Later, never waiting: the timings of frames that have completed.
//!     for frame in core.take_timings()? {
//!         println!("frame {}: {:.3} ms on the GPU", frame.index, frame.gpu_total_ms);
//!     }
//!     Ok(())
//! }
//! ```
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
pub use env::lights::{cap_irradiance, Light};
pub use env::EnvMap;
pub use error::{Error, Result};
pub use graph::Culled;
pub use occlusion::{Method, TraceParams, VoxelFilter};
pub use occlusion_core::{
    CoreSettings, DebugView, DrawBuffers, FrameInputs, FrameSettings, Geometry, HostDevice, HostDraw, HostGeometry,
    HostImage, IndexWidth, MapSize, OcclusionCore, PositionFormat, Revoxelize, SpecularOutput,
};
pub use passes::cone_trace::VISIBILITY_FORMAT;
pub use passes::gbuffer_conventions::{DepthConvention, GBufferConventions, NormalEncoding};
pub use passes::resolve::{OutputFormat, OutputQuantity, HDR_FORMAT};
pub use passes::specular_occlusion::SPECULAR_FORMAT;
pub use passes::voxelize::VoxelizerChoice;
pub use profile::{FrameClock, FrameTiming, PassTiming, ScopeTiming};
pub use scene::{Aabb, Scene};
pub use voxel::{VoxelGrid, VoxelMips};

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
