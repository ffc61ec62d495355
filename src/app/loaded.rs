//! What a command loads before any GPU work (`Loaded`: scene, environment,
//! device, shaders, motion), the camera a scene is seen from by default,
//! and the flags mapped onto the renderer's settings.

use super::RenderArgs;
use crate::camera::Camera;
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::gpu::{Context, Gpu, GpuOptions};
use crate::renderer::{RenderSettings, Renderer};
use crate::scene::motion::Motion;
use crate::scene::Scene;
use crate::shaders::Shaders;
use glam::Vec3;

/// Scene, environment, device and shaders, loaded before any GPU work.
/// Poses over one cycle of a scene's motion that the voxel grid encloses.
const MOTION_SAMPLES: u32 = 64;

pub struct Loaded {
    pub gpu: Gpu,
    pub shaders: Shaders,
    pub scene: Scene,
    pub scene_name: String,
    pub env: EnvMap,
    /// The scene's animations and the --animate motions.
    pub motion: Motion,
}

impl Loaded {
    pub fn new(args: &RenderArgs) -> Result<Loaded> {
        Self::with_gpu(args, Context::new)
    }

    /// As `new`, with the device opened by `open` (the viewer's, for a window).
    pub fn with_gpu(args: &RenderArgs, open: impl FnOnce(&GpuOptions) -> Result<Gpu>) -> Result<Loaded> {
        args.check()?;
        let (scene, scene_name) = match &args.scene {
            Some(p) => (Scene::from_spec(p)?, p.clone()),
            None => (Scene::default_scene(), "default".to_string()),
        };
        let env_path = args.env_path();
        let env = EnvMap::load_exr(&env_path)?;
        let shaders = match &args.shader_dir {
            Some(d) => Shaders::from_dir(d.clone())?,
            None => Shaders::embedded(),
        };
        let motion = Motion::new(&scene, &args.animate).map_err(Error::Invalid)?;
        let gpu = open(&GpuOptions { device: args.gpu.device.clone(), validate: args.gpu.validate })?;
        Ok(Loaded { gpu, shaders, scene, scene_name, env, motion })
    }

    /// A still scene on a device already open (the sweep, tests): nothing
    /// moves, whatever animations the scene holds.
    pub fn still(gpu: Gpu, shaders: Shaders, scene: Scene, scene_name: String, env: EnvMap) -> Loaded {
        Loaded { gpu, shaders, scene, scene_name, env, motion: Motion::none() }
    }

    pub fn camera(&self, args: &RenderArgs) -> Camera {
        let b = self.scene.bounds();
        let (min, max) = if b.is_empty() { (Vec3::splat(-1.0), Vec3::splat(1.0)) } else { (b.min, b.max) };
        let mut cam = Camera::framing(min, max);
        if let Some(v) = self.scene.view {
            // The file's own camera; the target only sets the look-at and the
            // depth range, so it sits at the scene centre's distance.
            let distance = (b.center() - v.eye).dot(v.forward).abs().max((max - min).length() * 0.1).max(1e-12);
            cam = Camera { eye: v.eye, target: v.eye + v.forward * distance, up: v.up, fov_y_deg: v.fov_y_deg };
        } else if args.scene.is_none() {
            // The default scene's objects sit in the middle of an 8 m ground
            // plane; framing the whole plane would leave them small.
            cam.eye = Vec3::new(2.8, 2.3, 4.4);
            cam.target = Vec3::new(0.0, 0.45, 0.2);
        }
        if let Some(fov) = args.fov_y {
            cam.fov_y_deg = fov;
        }
        if let Some(up) = args.up {
            cam.up = up;
        }
        if let Some(t) = args.target {
            cam.target = t;
        }
        if let Some(e) = args.eye {
            cam.eye = e;
        }
        cam
    }

    pub fn renderer(&self, args: &RenderArgs) -> Result<Renderer> {
        let camera = self.camera(args);
        if let (Err(e), None) = (camera.validate(), args.eye) {
            // The camera framing the scene, not a flag, is out of range: say
            // so (a 1e18 scene blamed an --eye never given).
            let b = self.scene.bounds();
            return Err(Error::Invalid(format!(
                "scene {}: the camera that frames its bounds {:?}..{:?} is not usable ({e}); give --eye and --target",
                self.scene_name,
                b.min.to_array(),
                b.max.to_array()
            )));
        }
        let settings = RenderSettings {
            size: [args.width, args.height],
            camera,
            exposure: args.exposure,
            frame: args.frame,
            capture: false,
        };
        let mut core = args.core;
        if !self.motion.is_static() {
            // The grid holds the scene wherever it is in the frames rendered
            // and over one cycle of its motion (what `view` loops), so the
            // two commands voxelize alike.
            let period = self.motion.period(&self.scene);
            let cycle = (0..=MOTION_SAMPLES).map(|k| period * k as f32 / MOTION_SAMPLES as f32);
            let times = (0..args.warmup + args.frames).map(|i| args.time_of(i)).chain(cycle);
            core.voxel_bounds = Some(self.motion.bounds_over(&self.scene, times));
        }
        Renderer::new(&self.gpu, &self.shaders, &self.scene, &self.env, core, settings)
    }
}
