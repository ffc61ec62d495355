//! What a run's profile records of its settings (design.md §6 `settings`):
//! the core's and the frame's settings, serialized by their own structs
//! (`occlusion_core::settings`, so a new setting is recorded without a line
//! here), then as the run used them: `null` where the method has no use for
//! a setting, the voxelizer and density the run resolved; and the run's
//! own: scene, size, camera, frames, shaders and motion.

use super::{Loaded, RenderArgs};
use crate::occlusion_core::settings::applies;
use crate::occlusion_core::{CoreSettings, FrameSettings};
use crate::renderer::Renderer;
use serde::Serialize;
use serde_json::{json, Value};

#[derive(Serialize)]
struct RunRecord {
    #[serde(flatten)]
    core: CoreSettings,
    #[serde(flatten)]
    frame: FrameSettings,
    /// Lights extracted and traced (multi only).
    lights: Option<u32>,
    width: u32,
    height: u32,
    scene: String,
    env: String,
    triangles: usize,
    camera: CameraSettings,
    /// Measured frames (`--frames`); `warmup` more ran before them.
    frames: u32,
    warmup: u32,
    /// Khronos validation (and synchronization validation) on: it slows
    /// recording and submission a lot.
    validation: bool,
    shaders: ShaderSource,
    /// What moved between frames; None for a static scene.
    motion: Option<MotionSettings>,
}

/// A moving scene's settings: they decide what each frame re-voxelizes.
#[derive(Serialize)]
struct MotionSettings {
    /// The scene's glTF animations play.
    animations: bool,
    /// `--animate` NODE:spin|orbit, as given.
    animate: Vec<String>,
    /// `--time-step`: seconds between frames.
    time_step: f32,
    /// `--revoxelize` (the core's, repeated where a reader of motion looks).
    revoxelize: String,
}

#[derive(Serialize)]
struct CameraSettings {
    eye: [f32; 3],
    target: [f32; 3],
    up: [f32; 3],
    fov_y_deg: f32,
}

/// Which shader sources ran: `embedded` (compiled into the binary) or the
/// `--shader-dir` path, and the hash of those sources.
#[derive(Serialize)]
struct ShaderSource {
    origin: String,
    source_hash: String,
}

/// The profile's `settings` of a run of `args` rendered by `r`.
pub fn profile_settings(args: &RenderArgs, loaded: &Loaded, r: &Renderer) -> Value {
    let core = *r.core_settings();
    let multi = core.method == crate::occlusion::Method::Multi;
    let c = r.settings.camera;
    let record = RunRecord {
        core,
        frame: r.settings.frame,
        lights: multi.then_some(r.lights().len() as u32),
        width: args.width,
        height: args.height,
        scene: loaded.scene_name.clone(),
        env: loaded.env.name.clone(),
        triangles: r.triangles(),
        camera: CameraSettings { eye: c.eye.into(), target: c.target.into(), up: c.up.into(), fov_y_deg: c.fov_y_deg },
        frames: args.frames,
        warmup: args.warmup,
        validation: r.gpu.validation_enabled,
        shaders: ShaderSource {
            origin: args.shader_dir.as_ref().map(|d| d.display().to_string()).unwrap_or_else(|| "embedded".into()),
            source_hash: loaded.shaders.source_hash().to_string(),
        },
        motion: (!loaded.motion.is_static()).then(|| MotionSettings {
            animations: loaded.scene.rig.animates(),
            animate: args.animate.iter().map(|a| format!("{}:{}", a.target, a.motion.name())).collect(),
            time_step: args.time_step,
            revoxelize: core.revoxelize.name().into(),
        }),
    };
    let mut v = serde_json::to_value(&record).expect("the settings serialize");
    let fields = v.as_object_mut().expect("an object");
    for (key, value) in fields.iter_mut() {
        if !applies(core.method, key) {
            *value = Value::Null;
        }
    }
    // As used: the grid and the conservative rasterization that filled it
    // (none without voxels), the density the tracer ran with.
    let voxels = r.voxel_setup();
    fields.insert("voxels".into(), json!(voxels.map(|(g, _)| g.resolution)));
    fields.insert("voxelizer".into(), json!(voxels.map(|(_, k)| format!("{k:?}").to_lowercase())));
    if core.method.traces() {
        fields.insert("cone_density".into(), json!(r.settings.frame.density(core.voxel_mips)));
    }
    v
}
