//! One captured frame and the cone tracer's f64 twin at its trace pixels:
//! what the cone-tracing and upsample cases measure on.

use super::{Check, Ctx};
use crate::camera::Camera;
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::hemisphere::{ConeSet, SectorLayout};
use crate::occlusion::twin::trace_pixel;
use crate::occlusion::{Method, TraceParams, VoxelFilter};
use crate::occlusion_core::CoreSettings;
use crate::passes::resolve::OutputQuantity;
use crate::renderer::{FrameImages, RenderSettings, Renderer, TraceCapture};
use crate::scene::Scene;
use glam::Vec3;

/// What a case's renderer is made with and what its frame renders.
pub struct Setup {
    pub core: CoreSettings,
    pub render: RenderSettings,
}

pub struct Traced {
    pub core: CoreSettings,
    pub settings: RenderSettings,
    pub images: FrameImages,
    pub capture: TraceCapture,
    /// The G-buffer's normals (RGBA16F, as the upsample and resolve read them).
    pub normal: Vec<[f32; 4]>,
    /// Every output value finite (HDR image and both visibility images).
    pub finite: Check,
}

/// Settings of a small multi frame (N = 3) with float filter weights, the
/// numbers the twin computes (design.md, `--voxel-filter`).
pub fn settings(size: [u32; 2], eye: Vec3, target: Vec3, voxels: u32) -> Setup {
    let camera = Camera { eye, target, up: Vec3::Y, fov_y_deg: 45.0 };
    let mut render = RenderSettings::new(size, camera, OutputQuantity::Irradiance);
    render.frame.voxel_filter = VoxelFilter::Exact;
    render.capture = true;
    let core = CoreSettings { method: Method::Multi, sectors: 3, voxels, ..CoreSettings::default() };
    Setup { core, render }
}

impl Traced {
    /// The frame's tracer parameters (what the twin traces with).
    pub fn trace(&self) -> TraceParams {
        self.settings.frame.trace_params(self.core.voxel_mips)
    }
}

pub fn render(ctx: &Ctx, scene: &Scene, env: &EnvMap, setup: Setup) -> Result<Traced> {
    let mut r = Renderer::new(&ctx.gpu, &ctx.shaders, scene, env, setup.core, setup.render)?;
    r.render_frame(true)?;
    let images = r.read_images()?;
    let capture = r.read_capture()?;
    let normal = r.read_gbuffer()?.normal;
    let values = images.hdr.iter().chain(&capture.visibility).chain(&capture.trace_visibility).flatten();
    let finite = Check::finite("HDR and visibility values", values);
    Ok(Traced { core: *r.core_settings(), settings: r.settings.clone(), images, capture, normal, finite })
}

/// The tracer's AO and sector visibilities against the twin's at every
/// trace pixel on geometry that `keep` accepts (world position, normal).
pub struct TwinComparison {
    pub pixels: usize,
    /// Worst |GPU − twin| over AO and the sector visibilities.
    pub worst: f64,
    /// The GPU's AO at those pixels.
    pub ao: Vec<f64>,
}

pub fn against_twin(t: &Traced, keep: impl Fn(glam::DVec3, glam::DVec3) -> bool) -> Result<TwinComparison> {
    let c = &t.capture;
    let s = &t.core;
    let cones = ConeSet::new(s.cones).map_err(Error::Invalid)?;
    let layout = SectorLayout::new(&cones, s.sectors).map_err(Error::Invalid)?;
    let voxels = c.pyramid();
    let trace = t.trace();
    let mut out = TwinComparison { pixels: 0, worst: 0.0, ao: Vec::new() };
    for y in 0..c.trace_size[1] {
        for x in 0..c.trace_size[0] {
            let Some((world, n)) = c.trace_point([x, y]).filter(|(p, n)| keep(*p, *n)) else { continue };
            let cpu = trace_pixel(&voxels, &c.grid, &cones, &layout, &trace, world, n, &[]);
            let ao = c.trace_tile(0, [x, y])[0] as f64;
            let mut worst = (ao - cpu.ao).abs();
            for (i, want) in cpu.sectors.iter().enumerate() {
                let got = c.trace_sector(i as u32, [x, y]) as f64;
                worst = worst.max((got - want).abs());
            }
            out.worst = out.worst.max(worst);
            out.ao.push(ao);
            out.pixels += 1;
        }
    }
    Ok(out)
}
