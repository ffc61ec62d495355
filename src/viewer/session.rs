//! The viewer's GPU side: the loaded scene, environment and shaders, the
//! window's swapchain, the renderer, and what each key's change costs.
//!
//! A frame: (re)make the swapchain if it is stale, take its size as the
//! render size, wait for the frame slot, acquire with that slot's
//! semaphore, render into the acquired image (`Renderer::render_frame_to`)
//! and present it.
//!
//! Changes: what `RenderSettings` lets change between frames (camera, size,
//! trace scale, a debug view among the visibility views of a tracing
//! method) is set on the renderer; an environment goes through
//! `Renderer::set_env` (its prefilters run again, the voxels stay); a
//! change of what `CoreSettings` lists makes a new renderer from the
//! already loaded scene, environment and shaders, with the sector maps
//! from the disk cache where it holds them, as `dirocc render` does.

use super::modes::{next_method, next_sectors, next_trace_factor, next_view, trace_scale, view_name, view_valid};
use super::say;
use super::timing::Timings;
use crate::app::sector_cache::SectorCache;
use crate::app::{load_cached_maps, store_cached_maps, Loaded};
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::gpu::{vk, Acquired, Buffer, Swapchain};
use crate::occlusion::Method;
use crate::occlusion_core::CoreSettings;
use crate::renderer::{FrameImages, PresentTarget, RenderSettings, Renderer};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The folder E cycles through.
pub const ENV_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/env");

/// What a frame came to.
pub enum Frame {
    /// Presented; with the images when a readback was asked for (`display`
    /// is the presented image as copied back from the swapchain).
    Presented(Option<FrameImages>),
    /// The swapchain was out of date: made anew next frame, nothing drawn.
    Skipped,
}

/// The sector-map disk cache and the key of maps the next frame
/// prefilters, to be stored once it has.
struct MapsCache {
    cache: SectorCache,
    store: Option<String>,
}

pub struct Session {
    // Field order is drop order: the renderer and the screenshot buffer
    // before the swapchain, everything before the device (`loaded.gpu`).
    pub renderer: Renderer,
    shot: Option<Buffer>,
    swapchain: Swapchain,
    /// The swapchain must be made anew before the next frame (a resize, an
    /// out-of-date or suboptimal present).
    pub stale: bool,
    cache: Option<MapsCache>,
    /// N for `multi`: N changes it under the other methods too, without a
    /// rebuild, and the next switch to multi uses it.
    sectors: usize,
    envs: Vec<PathBuf>,
    env_index: Option<usize>,
    pub timings: Timings,
    pub loaded: Loaded,
}

fn env_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(ENV_DIR)
        .map(|dir| dir.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().and_then(|e| e.to_str()) == Some("exr"));
    files.sort();
    files
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// The `CoreSettings` fields that differ, as "method ao → multi".
fn core_changes(a: &CoreSettings, b: &CoreSettings) -> String {
    let mut out = vec![];
    if a.method != b.method {
        out.push(format!("method {} → {}", a.method.name(), b.method.name()));
    }
    if a.sectors != b.sectors {
        out.push(format!("N {} → {}", a.sectors, b.sectors));
    }
    if a.voxel_view != b.voxel_view {
        out.push(format!(
            "voxel view {}",
            if b.voxel_view { "needs the voxel ray-marcher" } else { "no longer shown" }
        ));
    }
    if a.visibility_view != b.visibility_view {
        let what = if b.visibility_view { "needs the cone tracer" } else { "no longer needs the tracer" };
        out.push(format!("a visibility view under {} {what}", b.method.name()));
    }
    if out.is_empty() {
        out.push(format!("{a:?} → {b:?}"));
    }
    out.join(", ")
}

/// Swapchain texels (BGRA or RGBA, 8 bits each) as RGBA.
fn to_rgba(bytes: &[u8], format: vk::Format) -> Vec<u8> {
    match format {
        vk::Format::B8G8R8A8_UNORM => bytes.chunks_exact(4).flat_map(|p| [p[2], p[1], p[0], p[3]]).collect(),
        _ => bytes.to_vec(),
    }
}

impl Session {
    /// `env` is the path the loaded environment came from.
    pub fn new(
        loaded: Loaded,
        env: &Path,
        swapchain: Swapchain,
        renderer: Renderer,
        cache: Option<PathBuf>,
    ) -> Result<Session> {
        let envs = env_files();
        let current = envs.iter().position(|p| same_file(p, env));
        let sectors = renderer.core_settings().sectors;
        let mut s = Session {
            renderer,
            shot: None,
            swapchain,
            stale: true,
            cache: cache.map(|dir| MapsCache { cache: SectorCache::new(dir), store: None }),
            sectors,
            envs,
            env_index: current,
            timings: Timings::default(),
            loaded,
        };
        s.prepare_maps()?;
        Ok(s)
    }

    /// Makes the swapchain anew if it is stale or missing, for a window of
    /// `window` pixels. Returns the render size, None while it is zero (a
    /// minimized window: no frame until the next resize).
    pub fn prepare(&mut self, window: [u32; 2]) -> Result<Option<[u32; 2]>> {
        if self.stale || !self.swapchain.ready() {
            if !self.swapchain.recreate(window)? {
                return Ok(None);
            }
            self.stale = false;
        }
        Ok(Some(self.swapchain.extent))
    }

    /// Renders and presents one frame (after `prepare` returned a size).
    pub fn frame(&mut self, camera: crate::camera::Camera, readback: bool) -> Result<Frame> {
        let [w, h] = self.swapchain.extent;
        let r = &mut self.renderer;
        r.settings.size = [w, h];
        r.settings.camera = camera;
        // What can fail before the submission comes before the acquire:
        // an acquired image's semaphore must then be waited on.
        if readback {
            if !self.swapchain.readable {
                return Err(Error::Invalid(
                    "--screenshot: this surface's swapchain images cannot be copied (no TRANSFER_SRC usage)".into(),
                ));
            }
            crate::passes::readback::ensure(
                &r.gpu,
                &mut self.shot,
                "presented image readback",
                w as u64 * h as u64 * 4,
            )?;
        }
        let slot = r.wait_next_slot()?;
        let (index, suboptimal) = match self.swapchain.acquire(slot)? {
            Acquired::OutOfDate => {
                self.stale = true;
                return Ok(Frame::Skipped);
            }
            Acquired::Image { index, suboptimal } => (index, suboptimal),
        };
        let target = PresentTarget {
            image: self.swapchain.image(index),
            acquired: self.swapchain.acquired(slot),
            rendered: self.swapchain.rendered(index),
            readback: self.shot.as_ref().filter(|_| readback),
        };
        r.render_frame_to(readback, Some(&target))?;
        self.stale |= self.swapchain.present(index)? || suboptimal;
        self.timings.push(r.timings.drain(..));
        if let Some(c) = &mut self.cache {
            if let Some(key) = c.store.take() {
                // The first frame of new maps made them; keep them for later runs.
                store_cached_maps(&c.cache, &key, &mut self.renderer)?;
            }
        }
        if !readback {
            return Ok(Frame::Presented(None));
        }
        let mut images = self.renderer.read_images()?;
        let shot = self.shot.as_ref().ok_or_else(|| Error::Invalid("no screenshot buffer".into()))?;
        images.display = to_rgba(&shot.read()?[..(w * h * 4) as usize], self.swapchain.format);
        Ok(Frame::Presented(Some(images)))
    }

    /// Loads the sector maps from the cache where it holds them, else marks
    /// them to be stored after the next frame prefilters them.
    fn prepare_maps(&mut self) -> Result<&'static str> {
        let Some(key) = self.renderer.sector_maps_key() else { return Ok("no sector maps") };
        let Some(c) = &mut self.cache else { return Ok("sector maps prefiltered in the next frame (--no-cache)") };
        if load_cached_maps(&c.cache, &key, &mut self.renderer)? {
            c.store = None;
            Ok("sector maps loaded from the cache")
        } else {
            c.store = Some(key);
            Ok("sector maps prefiltered in the next frame, then cached")
        }
    }

    /// Applies `change` to the render settings: per frame where the core
    /// allows, else through a new renderer. `what` names the key's change.
    fn apply(&mut self, what: &str, change: impl FnOnce(&mut CoreSettings, &mut RenderSettings)) -> Result<()> {
        let old = *self.renderer.core_settings();
        let (mut core, mut settings) = (old, self.renderer.settings.clone());
        change(&mut core, &mut settings);
        let new = Renderer::core_for(core, &settings);
        if old == new {
            self.renderer.settings = settings;
            say(format!("{what}: a per-frame setting, nothing rebuilt"));
            return Ok(());
        }
        let why = core_changes(&old, &new);
        let t0 = Instant::now();
        // The medians start over with the new settings.
        self.renderer.wait_all()?;
        self.renderer.timings.clear();
        self.timings.clear();
        let l = &self.loaded;
        let kept = match Renderer::new(&l.gpu, &l.shaders, &l.scene, &l.env, new, settings) {
            Ok(mut r) => {
                // The voxels (and the scene's pose) carry over where the
                // change does not touch them.
                let kept = r.adopt_voxels(&mut self.renderer)?;
                // Assigning drops the old renderer.
                self.renderer = r;
                kept
            }
            Err(e) => {
                say(format!("{what}: refused ({e}); the settings stay as they were"));
                return Ok(());
            }
        };
        let maps = self.prepare_maps()?;
        let voxels = match (self.renderer.voxel_setup(), kept) {
            (Some((grid, _)), true) => format!("voxels ({}³) kept, nothing voxelized", grid.resolution),
            (Some((grid, _)), false) => format!("voxels ({}³) made in the next frame", grid.resolution),
            (None, _) => "no voxels".into(),
        };
        say(format!(
            "{what}: rebuilt the occlusion core ({why}) in {:.2} s from the loaded scene, environment and shaders; \
             {voxels}; {maps}",
            t0.elapsed().as_secs_f64()
        ));
        Ok(())
    }

    /// M: the next method. Views it lacks fall back to the shaded frame.
    pub fn cycle_method(&mut self) -> Result<()> {
        let method = next_method(self.renderer.core_settings().method);
        let sectors = self.sectors;
        let mut what = format!("M: method {}", method.name());
        if !view_valid(self.renderer.settings.frame.debug_view, method) {
            what += " (debug view back to none: it needs multi)";
        }
        self.apply(&what, |c, s| {
            c.method = method;
            if method == Method::Multi {
                c.sectors = sectors;
            }
            if !view_valid(s.frame.debug_view, method) {
                s.frame.debug_view = None;
            }
        })
    }

    /// N: the next sector count the cones allow.
    pub fn cycle_sectors(&mut self) -> Result<()> {
        self.sectors = next_sectors(self.sectors, self.renderer.core_settings().cones);
        let n = self.sectors;
        if self.renderer.core_settings().method != Method::Multi {
            say(format!("N: {n} sectors, used once the method is multi (nothing rebuilt)"));
            return Ok(());
        }
        self.apply(&format!("N: {n} sectors"), |c, _| c.sectors = n)
    }

    /// T: the next trace scale.
    pub fn cycle_trace_scale(&mut self) -> Result<()> {
        let f = next_trace_factor(self.renderer.settings.frame.trace_factor()?);
        self.apply(&format!("T: trace scale {}", trace_scale(f)), |_, s| s.frame.trace_scale = trace_scale(f))
    }

    /// V: the next debug view the method has.
    pub fn cycle_view(&mut self) -> Result<()> {
        let view = next_view(self.renderer.settings.frame.debug_view, self.renderer.core_settings().method);
        self.apply(&format!("V: debug view {}", view_name(view)), |_, s| s.frame.debug_view = view)
    }

    /// E: the next environment of assets/env. The core keeps its voxels and
    /// pipelines; the next frame runs the environment's prefilters.
    pub fn cycle_env(&mut self) -> Result<()> {
        if self.envs.is_empty() {
            say(format!("E: no .exr files in {ENV_DIR}"));
            return Ok(());
        }
        let i = self.env_index.map_or(0, |i| (i + 1) % self.envs.len());
        let path = self.envs[i].clone();
        let t0 = Instant::now();
        let env = match EnvMap::load_exr(&path) {
            Ok(env) => env,
            Err(e) => {
                say(format!("E: {e}; the environment stays"));
                return Ok(());
            }
        };
        if let Err(e) = self.renderer.set_env(&env) {
            say(format!("E: {}: refused ({e}); the environment stays", path.display()));
            return Ok(());
        }
        self.env_index = Some(i);
        self.loaded.env = env;
        // set_env waited for every frame: the medians start over.
        self.renderer.timings.clear();
        self.timings.clear();
        let maps = self.prepare_maps()?;
        say(format!(
            "E: environment {} (loaded in {:.2} s): its prefilters run in the next frame, nothing else rebuilt; {maps}",
            self.loaded.env.name,
            t0.elapsed().as_secs_f64()
        ));
        Ok(())
    }

    /// Places the scene as its motion has it at time `t` for the next
    /// frame (instances that did not move cost nothing).
    pub fn pose(&mut self, t: f32) -> Result<()> {
        if self.loaded.motion.is_static() {
            return Ok(());
        }
        let pose = self.loaded.motion.transforms_at(&self.loaded.scene, t);
        self.renderer.set_instance_transforms(&pose)
    }

    /// The settings a title shows: method, N, trace scale, debug view.
    pub fn describe(&self) -> String {
        let (c, s) = (self.renderer.core_settings(), &self.renderer.settings.frame);
        let mut d = c.method.name().to_string();
        if c.method == Method::Multi {
            d += &format!(" N={}", c.sectors);
        }
        if c.traces() {
            d += &format!(" trace {}", s.trace_scale);
        }
        if s.debug_view.is_some() {
            d += &format!(" view {}", view_name(s.debug_view));
        }
        format!("{d}, {}", self.loaded.env.name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swapchain_texels_come_back_as_rgba() {
        let bgra = [3u8, 2, 1, 255, 30, 20, 10, 0];
        assert_eq!(to_rgba(&bgra, vk::Format::B8G8R8A8_UNORM), [1, 2, 3, 255, 10, 20, 30, 0]);
        assert_eq!(to_rgba(&bgra, vk::Format::R8G8B8A8_UNORM), bgra);
    }

    #[test]
    fn the_environment_cycle_is_the_committed_hdris() {
        let names: Vec<String> =
            env_files().iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
        assert!(names.len() >= 2 && names.contains(&"sky.exr".to_string()), "{names:?}");
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted);
    }
}
