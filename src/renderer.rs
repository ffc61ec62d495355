//! Builds, each frame, the frame graph the scene calls for, and runs it with
//! two frames in flight. Passes whose inputs did not change are left out
//! with their reason (the environment prefilter after the first frame).

use crate::camera::Camera;
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::gpu::{Buffer, Gpu, Image};
use crate::graph::{to_dot, Culled, ExecutedFrame, FrameGraph, FrameResources, ImportState, ResourceStates};
use crate::passes::env_irradiance::{EnvGpu, EnvIrradiancePass};
use crate::passes::gbuffer::GBufferPass;
use crate::passes::readback;
use crate::passes::resolve::{OutputQuantity, ResolvePass};
use crate::passes::tonemap::TonemapPass;
use crate::passes::voxel_debug::VoxelDebugPass;
use crate::passes::voxel_mips::VoxelMipsPass;
use crate::passes::voxelize::{VoxelizePass, VoxelizerChoice};
use crate::scene::Scene;
use crate::scene_gpu::SceneGpu;
use crate::shaders::Shaders;
use crate::voxel::VoxelGrid;

pub const FRAMES_IN_FLIGHT: usize = 2;
/// Timestamp pool capacity, in passes per frame.
const MAX_PASSES: u32 = 32;

#[derive(Clone, Debug)]
pub struct RenderSettings {
    pub size: [u32; 2],
    pub camera: Camera,
    pub quantity: OutputQuantity,
    pub exposure: f32,
    /// Voxel grid resolution per axis.
    pub voxels: u32,
    pub voxelizer: VoxelizerChoice,
    pub debug_view: Option<DebugView>,
    /// Mip level the voxel debug view marches.
    pub debug_level: u32,
}

impl RenderSettings {
    pub fn new(size: [u32; 2], camera: Camera, quantity: OutputQuantity) -> Self {
        RenderSettings {
            size,
            camera,
            quantity,
            exposure: 1.0,
            voxels: 256,
            voxelizer: VoxelizerChoice::Auto,
            debug_view: None,
            debug_level: 0,
        }
    }
}

/// `--debug-view`: an intermediate image instead of the shaded frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DebugView {
    /// Ray-march the voxel grid (level `--debug-level`).
    Voxels,
}

/// The voxel grid of the scene and the passes that fill and show it.
struct Voxels {
    grid: VoxelGrid,
    image: Image,
    voxelize: VoxelizePass,
    mips: VoxelMipsPass,
    debug: VoxelDebugPass,
    /// Frame that voxelized the (static) scene.
    made: Option<u64>,
}

#[derive(Clone, Debug)]
pub struct PassTiming {
    pub name: String,
    pub gpu_ms: f64,
}

#[derive(Clone, Debug)]
pub struct FrameTiming {
    pub index: u64,
    pub gpu_total_ms: f64,
    pub cpu_record_ms: f64,
    pub passes: Vec<PassTiming>,
    pub culled: Vec<Culled>,
}

/// What the final frame's readback holds.
pub struct FrameImages {
    pub width: u32,
    pub height: u32,
    /// Linear RGBA, A = 1 on geometry and 0 on background.
    pub hdr: Vec<[f32; 4]>,
    /// Tonemapped sRGB RGBA8.
    pub display: Vec<u8>,
}

pub struct Renderer {
    pub gpu: Gpu,
    gbuffer: GBufferPass,
    env_irradiance: EnvIrradiancePass,
    resolve: ResolvePass,
    tonemap: TonemapPass,
    scene: SceneGpu,
    env: EnvGpu,
    irradiance: Image,
    /// Bumped when the environment changes; the prefilter runs when the map lags.
    env_version: u64,
    irradiance_made: Option<(u64, u64)>,
    states: ResourceStates,
    frames: Vec<FrameResources>,
    frame_index: u64,
    hdr_readback: Option<Buffer>,
    display_readback: Option<Buffer>,
    readback_size: Option<[u32; 2]>,
    voxels: Option<Voxels>,
    pub timings: Vec<FrameTiming>,
    pub settings: RenderSettings,
}

impl Renderer {
    pub fn new(
        gpu: &Gpu,
        shaders: &Shaders,
        scene: &Scene,
        env: &EnvMap,
        settings: RenderSettings,
    ) -> Result<Renderer> {
        check_settings(&settings)?;
        let frames = (0..FRAMES_IN_FLIGHT).map(|i| FrameResources::new(gpu, i, MAX_PASSES)).collect::<Result<_>>()?;
        // Only what a pass will read is built: voxels serve the voxel view
        // (and, with cone tracing, occlusion).
        let voxels = match settings.debug_view {
            Some(DebugView::Voxels) => {
                let grid = VoxelGrid::enclosing(scene.bounds(), settings.voxels).map_err(Error::Invalid)?;
                Some(Voxels {
                    grid,
                    image: VoxelizePass::create_volume(gpu, &grid)?,
                    voxelize: VoxelizePass::new(gpu, shaders, settings.voxelizer)?,
                    mips: VoxelMipsPass::new(gpu, shaders)?,
                    debug: VoxelDebugPass::new(gpu, shaders)?,
                    made: None,
                })
            }
            None => None,
        };
        Ok(Renderer {
            gpu: gpu.clone(),
            gbuffer: GBufferPass::new(gpu, shaders)?,
            env_irradiance: EnvIrradiancePass::new(gpu, shaders)?,
            resolve: ResolvePass::new(gpu, shaders)?,
            tonemap: TonemapPass::new(gpu, shaders)?,
            scene: SceneGpu::upload(gpu, scene)?,
            env: EnvGpu::upload(gpu, env)?,
            irradiance: EnvIrradiancePass::create_map(gpu)?,
            env_version: 0,
            irradiance_made: None,
            states: ResourceStates::default(),
            frames,
            frame_index: 0,
            hdr_readback: None,
            display_readback: None,
            readback_size: None,
            voxels,
            timings: Vec::new(),
            settings,
        })
    }

    pub fn triangles(&self) -> usize {
        self.scene.triangles
    }

    /// The voxel grid and which conservative rasterization fills it, if the frame uses voxels.
    pub fn voxel_setup(&self) -> Option<(VoxelGrid, VoxelizerChoice)> {
        self.voxels.as_ref().map(|v| (v.grid, v.voxelize.kind))
    }

    /// Replaces the environment; the next frame prefilters it again.
    pub fn set_env(&mut self, env: &EnvMap) -> Result<()> {
        self.wait_all()?;
        self.env = EnvGpu::upload(&self.gpu, env)?;
        self.env_version += 1;
        Ok(())
    }

    pub fn env_gpu(&self) -> &EnvGpu {
        &self.env
    }

    pub fn env_irradiance_pass(&self) -> &EnvIrradiancePass {
        &self.env_irradiance
    }

    /// The irradiance map as the resolve reads it, at world normals. Needs a
    /// rendered frame (the map is prefiltered in the first one).
    pub fn sample_irradiance_map(&mut self, shaders: &Shaders, normals: &[[f32; 3]]) -> Result<Vec<[f32; 3]>> {
        if !matches!(self.irradiance_made, Some((v, _)) if v == self.env_version) {
            return Err(Error::Invalid("the irradiance map is made by the first frame; render one first".into()));
        }
        self.wait_all()?;
        crate::passes::probe::PrefilteredLookup::new(&self.gpu, shaders)?.sample(&self.gpu, &self.irradiance, normals)
    }

    /// Builds this frame's graph. `readback` adds the copy of the HDR and
    /// display images for the CPU.
    fn build<'a>(&'a self, states: &ResourceStates, readback: bool) -> FrameGraph<'a> {
        let s = &self.settings;
        let mut g = FrameGraph::new();
        let env = g.import_image("env", &self.env.image, ImportState::Ready);
        let irradiance = g.import_image("irradiance_map", &self.irradiance, states.import("irradiance_map"));
        match self.irradiance_made {
            Some((version, frame)) if version == self.env_version => {
                g.skip("env_irradiance", format!("environment unchanged since frame {frame}"));
            }
            _ => self.env_irradiance.add(&mut g, &self.env, irradiance),
        }
        let scene = self.scene.import(&mut g);
        let gb = self.gbuffer.add(&mut g, &self.scene, scene, &s.camera, s.size);
        let mut hdr = self.resolve.add(&mut g, gb, irradiance, env, &s.camera, s.size, s.quantity);
        match &self.voxels {
            Some(v) => {
                let image = g.import_image("voxels", &v.image, states.import("voxels"));
                match v.made {
                    Some(frame) => g.skip("voxelize", format!("scene static since frame {frame}")),
                    None => {
                        v.voxelize.add(&mut g, &self.scene, scene, v.grid, image);
                        v.mips.add(&mut g, v.grid, image);
                    }
                }
                if s.debug_view == Some(DebugView::Voxels) {
                    // The shaded image is no longer a sink: the graph culls
                    // gbuffer, env_irradiance and resolve.
                    hdr = v.debug.add(&mut g, image, v.grid, s.debug_level, &s.camera, s.size);
                }
            }
            None => g.skip("voxelize", "no pass reads voxels (no occlusion and no voxel view)"),
        }
        let display = self.tonemap.add(&mut g, hdr, s.size, s.exposure);
        g.export(display);
        if readback {
            if let (Some(h), Some(d)) = (&self.hdr_readback, &self.display_readback) {
                let copy = |image, buffer, name: &str| readback::Copy { image, mip: 0, buffer, name: name.into() };
                readback::add(&mut g, states, vec![copy(hdr, h, "hdr readback"), copy(display, d, "display readback")]);
            }
        }
        g
    }

    /// The compiled graph of the next frame, as Graphviz DOT.
    pub fn dot(&self) -> Result<String> {
        let g = self.build(&self.states, false);
        let compiled = g.compile()?;
        Ok(to_dot(&g.desc, &compiled, &g.skipped))
    }

    /// Records and submits one frame; returns without waiting for the GPU.
    pub fn render_frame(&mut self, readback: bool) -> Result<()> {
        if readback {
            let [w, h] = self.settings.size;
            let px = w as u64 * h as u64;
            if self.hdr_readback.as_ref().map(|b| b.size < px * 16).unwrap_or(false) {
                // The old buffers may still be written by a frame in flight.
                self.wait_all()?;
            }
            readback::ensure(&self.gpu, &mut self.hdr_readback, "hdr readback", px * 16)?;
            readback::ensure(&self.gpu, &mut self.display_readback, "display readback", px * 4)?;
            self.readback_size = Some(self.settings.size);
        }
        let slot = (self.frame_index % FRAMES_IN_FLIGHT as u64) as usize;
        if let Some(done) = self.frames[slot].begin()? {
            self.timings.push(frame_timing(done));
        }
        let index = self.frame_index;
        // The graph borrows the renderer's passes and resources; the slot it
        // records into is moved out for the duration.
        let mut frames = std::mem::take(&mut self.frames);
        let result = self.build(&self.states, readback).execute(&self.gpu, &mut frames[slot], index);
        self.frames = frames;
        let (executed, states) = result?;
        self.frames[slot].slot.submit()?;
        // Only a submitted frame changes what the next one starts from.
        if executed.passes.iter().any(|p| p == "env_irradiance") {
            self.irradiance_made = Some((self.env_version, index));
        }
        if let Some(v) = self.voxels.as_mut().filter(|_| executed.passes.iter().any(|p| p == "voxelize")) {
            v.made = Some(index);
        }
        self.states.commit(states);
        self.frames[slot].pending = Some(executed);
        self.frame_index += 1;
        Ok(())
    }

    /// Waits for every frame in flight and collects its timings.
    pub fn wait_all(&mut self) -> Result<()> {
        for f in &mut self.frames {
            f.slot.wait()?;
        }
        let mut done: Vec<FrameTiming> = Vec::new();
        for f in &mut self.frames {
            if let Some(d) = f.collect()? {
                done.push(frame_timing(d));
            }
        }
        done.sort_by_key(|t| t.index);
        self.timings.extend(done);
        Ok(())
    }

    /// The images of the last frame rendered with `readback`.
    pub fn read_images(&mut self) -> Result<FrameImages> {
        self.wait_all()?;
        let ([w, h], Some(hb), Some(db)) =
            (self.readback_size.unwrap_or([0, 0]), &self.hdr_readback, &self.display_readback)
        else {
            return Err(Error::Invalid("no frame was rendered with readback".into()));
        };
        let px = (w * h) as usize;
        let hdr: &[[f32; 4]] = bytemuck::cast_slice(&hb.read()?[..px * 16]);
        Ok(FrameImages { width: w, height: h, hdr: hdr.to_vec(), display: db.read()?[..px * 4].to_vec() })
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        // Passes and resources are dropped before the frame slots (field
        // order); the GPU must be done with them first.
        let _ = self.wait_all();
    }
}

pub(crate) fn frame_timing((frame, ms): (ExecutedFrame, Vec<f64>)) -> FrameTiming {
    FrameTiming {
        index: frame.index,
        gpu_total_ms: frame.gpu_total_ms,
        cpu_record_ms: frame.cpu_record_ms,
        passes: frame.passes.into_iter().zip(ms).map(|(name, gpu_ms)| PassTiming { name, gpu_ms }).collect(),
        culled: frame.culled,
    }
}

fn check_settings(s: &RenderSettings) -> Result<()> {
    let [w, h] = s.size;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(Error::Invalid(format!("image size {w}x{h} is outside 1..=16384")));
    }
    s.camera.validate().map_err(Error::Invalid)?;
    if !(s.exposure.is_finite() && s.exposure > 0.0) {
        return Err(Error::Invalid(format!("exposure {} must be positive and finite", s.exposure)));
    }
    Ok(())
}
