//! The CLI's host of the occlusion core: its own device, G-buffer pass,
//! tonemap and readback, two frames in flight. Each frame it builds one
//! graph — G-buffer, the core's passes (`OcclusionCore::add_frame`),
//! tonemap — and submits it. Passes whose inputs did not change are left
//! out with their reason (the prefilters after the first frame, the
//! voxelization of a static scene), and so are passes the method does not
//! need (no voxels without occlusion, no upsample at trace-scale 1).

mod capture;
mod present;
pub mod voxelizer;

pub use crate::occlusion_core::{DebugView, DEFAULT_SECTORS};
pub use capture::{FrameImages, GBufferCapture, TraceCapture};
pub use present::PresentTarget;

use crate::camera::Camera;
use crate::env::lights::Light;
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::gpu::{Buffer, FrameSlot, Gpu};
use crate::graph::{to_dot, FrameGraph, ImageId};
use crate::occlusion_core::{
    CaptureItem, CoreSettings, FrameRequest, FrameSettings, Geometry, IndexWidth, OcclusionCore, PositionFormat,
};
use crate::passes::env_irradiance::EnvIrradiancePass;
use crate::passes::env_tables::EnvGpu;
use crate::passes::gbuffer::GBufferPass;
use crate::passes::readback;
use crate::passes::resolve::OutputQuantity;
use crate::passes::screen::Screen;
use crate::passes::tonemap::TonemapPass;
use crate::passes::voxelize::VoxelizerChoice;
use crate::profile::FrameTiming;
use crate::scene::Scene;
use crate::shaders::Shaders;
use crate::voxel::VoxelGrid;

pub const FRAMES_IN_FLIGHT: usize = 2;

/// The frame-in-flight slot of frame `index`.
fn slot_of(index: u64) -> usize {
    (index % FRAMES_IN_FLIGHT as u64) as usize
}

/// Largest image side a frame may have (the G-buffer's images).
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// The host renderer's per-frame settings: the image, the camera, the
/// tonemap and the core's per-frame half. What the core is made for
/// (`CoreSettings`) is given once, to `Renderer::new`.
#[derive(Clone, Debug)]
pub struct RenderSettings {
    pub size: [u32; 2],
    pub camera: Camera,
    pub exposure: f32,
    pub frame: FrameSettings,
    /// Copy the G-buffer (`Renderer::read_gbuffer`, any method) and, when
    /// tracing, the voxels and the trace inputs and outputs
    /// (`Renderer::read_capture`) back with the final frame: for tests,
    /// tools and the ray-traced reference.
    pub capture: bool,
}

impl RenderSettings {
    pub fn new(size: [u32; 2], camera: Camera, quantity: OutputQuantity) -> Self {
        let frame = FrameSettings { output_quantity: quantity, ..FrameSettings::default() };
        RenderSettings { size, camera, exposure: 1.0, frame, capture: false }
    }

    fn check(&self) -> Result<()> {
        let [w, h] = self.size;
        if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
            return Err(Error::Invalid(format!("image size {w}x{h} is outside 1..={MAX_IMAGE_SIDE}")));
        }
        self.camera.validate().map_err(Error::Invalid)?;
        if !(self.exposure.is_finite() && self.exposure > 0.0) {
            return Err(Error::Invalid(format!("exposure {} must be positive and finite", self.exposure)));
        }
        Ok(())
    }
}

pub struct Renderer {
    pub gpu: Gpu,
    gbuffer: GBufferPass,
    tonemap: TonemapPass,
    core: OcclusionCore,
    slots: Vec<FrameSlot>,
    hdr_readback: Option<Buffer>,
    display_readback: Option<Buffer>,
    readback_size: Option<[u32; 2]>,
    /// Host buffers of `settings.capture`, by resource.
    capture_buffers: Vec<(CaptureItem, Buffer)>,
    pub timings: Vec<FrameTiming>,
    /// What the next frame renders; the core's fixed half is `core_settings`.
    pub settings: RenderSettings,
}

impl Renderer {
    pub fn new(
        gpu: &Gpu,
        shaders: &Shaders,
        scene: &Scene,
        env: &EnvMap,
        core: CoreSettings,
        settings: RenderSettings,
    ) -> Result<Renderer> {
        Renderer::with_geometry(gpu, shaders, Geometry::Scene(scene), env, core, settings)
    }

    /// A renderer of `geometry`: a scene, or a host's buffers laid out as
    /// the scene upload lays them out (position and normal, 6 f32 per
    /// vertex), which the G-buffer pass draws too.
    pub fn with_geometry(
        gpu: &Gpu,
        shaders: &Shaders,
        geometry: Geometry,
        env: &EnvMap,
        core: CoreSettings,
        settings: RenderSettings,
    ) -> Result<Renderer> {
        settings.check()?;
        if let Geometry::Host(h) = &geometry {
            let drawn_as_uploaded = (h.vertex_stride, h.position_offset, h.position_format, h.index_width)
                == (24, 0, PositionFormat::F32x3, IndexWidth::U32)
                && h.draws.iter().all(|d| d.buffers.is_none());
            if !drawn_as_uploaded {
                return Err(Error::Invalid(
                    "the renderer's G-buffer pass draws a host's buffers only in the scene upload's layout \
                     (24-byte vertices, f32×3 position at 0, normal at 12, u32 indices), one pair for every draw"
                        .into(),
                ));
            }
        }
        let core = OcclusionCore::on(gpu, shaders, geometry, env, Renderer::core_for(core, &settings))?;
        // The core checks the per-frame half when a frame asks for it; a
        // constructor should refuse what the first frame would.
        core.request(settings.frame, settings.camera.view(settings.size), Screen::exact(settings.size), None)?;
        Ok(Renderer {
            gpu: gpu.clone(),
            gbuffer: GBufferPass::new(gpu, shaders)?,
            tonemap: TonemapPass::new(gpu, shaders)?,
            core,
            slots: (0..FRAMES_IN_FLIGHT).map(|i| FrameSlot::new(gpu, i)).collect::<Result<_>>()?,
            hdr_readback: None,
            display_readback: None,
            readback_size: None,
            capture_buffers: Vec::new(),
            timings: Vec::new(),
            settings,
        })
    }

    /// What `Renderer::new(.., core, settings)` makes its core for: `core`,
    /// with what the first frame's view shows, for two frames in flight.
    pub fn core_for(core: CoreSettings, settings: &RenderSettings) -> CoreSettings {
        CoreSettings { frames_in_flight: FRAMES_IN_FLIGHT, ..core.with_view(settings.frame.debug_view) }
    }

    /// What the core was made for (a renderer for others is a new `Renderer`).
    pub fn core_settings(&self) -> &CoreSettings {
        self.core.settings()
    }

    /// The extracted lights `multi` adds explicitly (empty for the baselines).
    pub fn lights(&self) -> &[Light] {
        self.core.lights()
    }

    /// Why lights were (not) extracted.
    pub fn light_reason(&self) -> &str {
        self.core.light_reason()
    }

    pub fn triangles(&self) -> usize {
        self.core.triangles()
    }

    /// The voxel grid and which conservative rasterization fills it, if the frame uses voxels.
    pub fn voxel_setup(&self) -> Option<(VoxelGrid, VoxelizerChoice)> {
        self.core.voxel_setup()
    }

    /// Places every instance of the scene (in `Scene::instances` order) for
    /// the next frame; see `OcclusionCore::set_instance_transforms`.
    pub fn set_instance_transforms(&mut self, transforms: &[glam::Mat4]) -> Result<()> {
        self.core.set_instance_transforms(transforms)
    }

    /// See `OcclusionCore::mark_dirty`.
    pub fn mark_dirty(&mut self, source: usize) -> Result<()> {
        self.core.mark_dirty(source)
    }

    /// See `OcclusionCore::add_instance` (a host's geometry only); waits
    /// for this renderer's frames first.
    pub fn add_instance(&mut self, draw: crate::occlusion_core::HostDraw) -> Result<usize> {
        self.wait_all()?;
        self.core.add_instance(draw)
    }

    /// See `OcclusionCore::remove_instance`.
    pub fn remove_instance(&mut self, source: usize) -> Result<()> {
        self.core.remove_instance(source)
    }

    /// Takes over `old`'s scene pose and voxels where this renderer's
    /// settings build them the same way (`OcclusionCore::adopt_voxels`):
    /// its first frame then voxelizes nothing. Waits for `old`'s frames.
    pub fn adopt_voxels(&mut self, old: &mut Renderer) -> Result<bool> {
        old.wait_all()?;
        self.wait_all()?;
        Ok(self.core.adopt_voxels(&mut old.core))
    }

    /// Replaces the environment; the next frame prefilters it again.
    /// On error the renderer keeps the old environment.
    pub fn set_env(&mut self, env: &EnvMap) -> Result<()> {
        self.wait_all()?;
        self.core.set_environment(env)
    }

    pub fn env_gpu(&self) -> &EnvGpu {
        self.core.env_gpu()
    }

    pub fn env_irradiance_pass(&self) -> &EnvIrradiancePass {
        self.core.env_irradiance_pass()
    }

    /// The irradiance map as the resolve reads it, at world normals. Needs a
    /// rendered frame (the map is prefiltered in the first one).
    pub fn sample_irradiance_map(&mut self, shaders: &Shaders, normals: &[[f32; 3]]) -> Result<Vec<[f32; 3]>> {
        self.wait_all()?;
        self.core.sample_irradiance_map(shaders, normals)
    }

    /// The sector maps as the resolve reads them, E_1..E_N per normal; None
    /// where the resolve reads the classic map instead. Needs a rendered frame.
    pub fn sample_sector_maps(
        &mut self,
        shaders: &Shaders,
        normals: &[[f32; 3]],
    ) -> Result<Option<Vec<Vec<[f32; 3]>>>> {
        self.wait_all()?;
        self.core.sample_sector_maps(shaders, normals)
    }

    /// The sector maps' content key (`OcclusionCore::sector_maps_key`) and
    /// texel count; None where the resolve reads the classic map.
    pub fn sector_maps_key(&self) -> Option<String> {
        // The voxel view culls the shading passes: no frame reads the maps.
        if self.settings.frame.debug_view == Some(DebugView::Voxels) {
            return None;
        }
        self.core.sector_maps_key()
    }

    pub fn sector_maps_texels(&self) -> Option<usize> {
        self.core.sector_maps_texels()
    }

    /// Loads the sector maps instead of prefiltering them (see the core's).
    pub fn load_sector_maps(&mut self, texels: &[[f32; 4]], source: &str) -> Result<()> {
        self.wait_all()?;
        self.core.load_sector_maps(texels, source)
    }

    /// The sector maps a rendered frame made, read back.
    pub fn read_sector_maps(&mut self) -> Result<Option<Vec<[f32; 4]>>> {
        self.wait_all()?;
        self.core.read_sector_maps()
    }

    /// Builds this frame's graph. `readback` adds the copy of the HDR and
    /// display images for the CPU; `present` the blit into a window's image.
    fn build<'a>(
        &'a self,
        request: &FrameRequest,
        readback: bool,
        present: Option<&PresentTarget<'a>>,
    ) -> Result<FrameGraph<'a>> {
        let s = &self.settings;
        let mut g = FrameGraph::new();
        let scene = self.core.import_scene(&mut g);
        let gb = self.gbuffer.add(&mut g, self.core.scene(), scene, request.view, s.size);
        let out = self.core.add_frame(&mut g, gb, Some(scene), request)?;
        let display = self.tonemap.add(&mut g, out.hdr, s.size, s.exposure);
        g.export(display);
        if let Some(target) = present {
            present::add(&mut g, self.core.states(), display, target);
        }
        if readback {
            if let (Some(h), Some(d)) = (&self.hdr_readback, &self.display_readback) {
                let copy = |image, buffer, name: &str| readback::Copy { image, mip: 0, buffer, name: name.into() };
                let mut copies = vec![copy(out.hdr, h, "hdr readback"), copy(display, d, "display readback")];
                for (item, buffer) in &self.capture_buffers {
                    let found: Option<&(CaptureItem, ImageId, u32)> = out.captured.iter().find(|c| c.0 == *item);
                    if let Some(&(_, image, mip)) = found {
                        copies.push(readback::Copy { image, mip, buffer, name: buffer.name.clone() });
                    }
                }
                readback::add(&mut g, self.core.states(), copies);
            }
        }
        Ok(g)
    }

    /// The compiled graph of the next frame, as Graphviz DOT.
    pub fn dot(&self) -> Result<String> {
        let g = self.build(&self.request()?, false, None)?;
        let compiled = g.compile()?;
        Ok(to_dot(&g.desc, &compiled, &g.skipped))
    }

    /// Records and submits one frame; returns without waiting for the GPU.
    pub fn render_frame(&mut self, readback: bool) -> Result<()> {
        self.render_frame_to(readback, None)
    }

    /// `render_frame`, ending in a window's image when `present` is given
    /// (see `present.rs`; the caller presents after this returns).
    pub fn render_frame_to(&mut self, readback: bool, present: Option<&PresentTarget>) -> Result<()> {
        self.settings.check()?;
        let request = self.request()?;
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
            if self.settings.capture && self.capture_buffers.is_empty() {
                self.capture_buffers = self.make_capture_buffers(request.trace_factor)?;
            }
        }
        let index = self.core.next_index();
        let slot = slot_of(index);
        self.slots[slot].wait()?;
        self.core.begin_slot(slot, &request.trace)?;
        self.collect_timings();
        self.slots[slot].begin()?;
        // The graph borrows the renderer's passes and the core; the core's
        // per-slot resources it records with are moved out for the duration.
        let mut frames = self.core.take_frames();
        let cmd = self.slots[slot].cmd;
        let recorded =
            self.build(&request, readback, present).and_then(|g| g.execute(&self.gpu, &mut frames[slot], cmd, index));
        let submitted = recorded.and_then(|mut r| {
            let begin = crate::gpu::monotonic_ns();
            match present {
                Some(p) => self.slots[slot].submit_with(&[(p.acquired, present::FIRST_USE)], &[p.rendered])?,
                None => self.slots[slot].submit()?,
            }
            r.0.clock.submit_ns = Some((begin, crate::gpu::monotonic_ns()));
            Ok(r)
        });
        match submitted {
            Ok(executed) => {
                // Only a submitted frame changes what the next one starts from.
                self.core.finish_frame(frames, slot, Some(executed), false);
                Ok(())
            }
            Err(e) => {
                self.core.finish_frame(frames, slot, None, false);
                Err(e)
            }
        }
    }

    /// The next frame's settings, resolved by the core.
    pub(super) fn request(&self) -> Result<FrameRequest> {
        let s = &self.settings;
        self.core.request(s.frame, s.camera.view(s.size), Screen::exact(s.size), None)
    }

    /// Waits for every frame in flight and collects its timings.
    pub fn wait_all(&mut self) -> Result<()> {
        for s in &mut self.slots {
            s.wait()?;
        }
        for slot in 0..self.slots.len() {
            self.core.frame_completed(slot)?;
        }
        self.collect_timings();
        Ok(())
    }

    /// Takes the timings the core has read (of frames whose slot was just
    /// waited for), adds the fence wait, and where the device could not
    /// calibrate its clock aligns each frame's first stamp with its submit.
    fn collect_timings(&mut self) {
        let mut done = self.core.take_collected_timings();
        done.sort_by_key(|t| t.index);
        for t in &mut done {
            // The slot's last wait was on this frame: its timings are read
            // right after that wait, before the slot is used again.
            t.clock.wait_ns = self.slots[slot_of(t.index)].last_wait_ns;
            if !t.clock.calibrated {
                t.clock.gpu_begin_ns = t.clock.submit_ns.map(|(begin, _)| begin as f64);
            }
        }
        self.timings.extend(done);
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        // The core's passes and resources are dropped before the slots
        // (field order); the GPU must be done with them first.
        let _ = self.wait_all();
    }
}
