//! `dirocc render` (the default command): renders the frames, writes the
//! image and the requested profile and trace, and prints the pass table.

use crate::app::output::{check_outputs, create_default_folder, Staged};
use crate::app::sector_cache::SectorCache;
use crate::app::{flag_name, load_cached_maps, print_stdout, store_cached_maps, Loaded, RenderArgs, DEFAULT_OUT};
use crate::error::{Error, Result};
use crate::occlusion::Method;
use crate::profile::{profile_json, table, CameraSettings, MotionSettings, ProfileSettings, ShaderSource};
use crate::renderer::Renderer;

/// Renders `args.frames` frames, writes the image and the requested reports.
/// Returns the renderer so callers (tests) can inspect timings and images.
pub fn render(args: &RenderArgs) -> Result<Renderer> {
    args.check()?;
    create_default_folder(&args.out, DEFAULT_OUT)?;
    let mut outputs = vec![("--out", args.out.as_path())];
    outputs.extend(args.profile.as_deref().map(|p| ("--profile", p)));
    outputs.extend(args.trace.as_deref().map(|p| ("--trace", p)));
    check_outputs(&outputs)?;
    let loaded = Loaded::new(args)?;
    let mut r = loaded.renderer(args)?;
    log::info!(
        "rendering {} ({} triangles) under {} at {}x{}, {} frame(s)",
        loaded.scene_name,
        r.triangles(),
        loaded.env.name,
        args.width,
        args.height,
        args.frames
    );
    // The cache and this run's key (digested once), where the run reads sector maps.
    let cache = args.sector_cache().and_then(|dir| Some((SectorCache::new(dir), r.sector_maps_key()?)));
    let cached = match &cache {
        Some((c, key)) => load_cached_maps(c, key, &mut r)?,
        None => false,
    };
    let total = args.warmup + args.frames;
    for i in 0..total {
        if !loaded.motion.is_static() {
            r.set_instance_transforms(&loaded.motion.transforms_at(&loaded.scene, args.time_of(i)))?;
        }
        r.render_frame(i + 1 == total)?;
    }
    if let (Some((c, key)), false) = (&cache, cached) {
        store_cached_maps(c, key, &mut r)?;
    }
    let images = r.read_images()?;
    for t in &mut r.timings {
        t.warmup = t.index < args.warmup as u64;
    }
    let mut staged = Staged::new();
    staged.image(&args.out, &images)?;
    let settings = profile_settings(args, &loaded, &r);
    if let Some(p) = &args.profile {
        let device = crate::profile::device_json(&r.gpu.info);
        staged.json(p, &profile_json(device, &settings, &r.timings))?;
    }
    if let Some(p) = &args.trace {
        staged.json(p, &crate::app::trace::trace_json(&r.timings))?;
    }
    staged.commit()?;
    // Through print_stdout: `dirocc render | head` must not panic after
    // the image is written.
    let mut report = format!("{}\n", table(&r.timings));
    for c in r.timings.last().map(|f| f.culled.clone()).unwrap_or_default() {
        report += &format!("left out: {} ({})\n", c.name, c.reason);
    }
    report += &format!("wrote {}\n", args.out.display());
    print_stdout(&report)?;
    if r.gpu.validation_enabled {
        let n = r.gpu.validation_messages();
        println!("validation: {n} message(s)");
        if n > 0 {
            return Err(Error::Invalid(format!("validation reported {n} message(s)")));
        }
    }
    Ok(r)
}

/// What the profile records of the run's settings (design.md §6).
fn profile_settings(args: &RenderArgs, loaded: &Loaded, r: &Renderer) -> ProfileSettings {
    ProfileSettings {
        method: args.method.name().into(),
        sectors: (args.method == Method::Multi).then_some(args.sectors as u32),
        lights: (args.method == Method::Multi).then_some(r.lights().len() as u32),
        max_lights: (args.method == Method::Multi).then_some(args.max_lights as u32),
        cones: args.method.traces().then_some(args.cones as u32),
        voxels: r.voxel_setup().map(|(g, _)| g.resolution),
        trace_scale: args.method.traces().then_some(args.trace_scale),
        width: args.width,
        height: args.height,
        scene: loaded.scene_name.clone(),
        env: loaded.env.name.clone(),
        triangles: r.triangles(),
        voxelizer: r.voxel_setup().map(|(_, k)| format!("{k:?}").to_lowercase()),
        voxel_mips: args.method.traces().then(|| args.voxel_mips.name().into()),
        cone_density: args.method.traces().then_some(args.density()),
        cone_step: args.method.traces().then_some(args.cone_step),
        guard_step: args.method.traces().then_some(args.guard_step),
        voxel_filter: args.method.traces().then(|| flag_name(&args.voxel_filter)),
        sector_map: (args.method == Method::Multi).then_some(args.sector_map),
        camera: {
            let c = r.settings.camera;
            CameraSettings { eye: c.eye.into(), target: c.target.into(), up: c.up.into(), fov_y_deg: c.fov_y_deg }
        },
        debug_view: args.debug_view.map(|v| v.to_string()),
        output_quantity: format!("{:?}", args.output_quantity).to_lowercase(),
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
            revoxelize: args.revoxelize.name().into(),
        }),
    }
}
