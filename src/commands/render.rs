//! `dirocc render` (the default command): renders the frames, writes the
//! image and the requested profile and trace, and prints the pass table.

use crate::app::output::{check_outputs, create_default_folder, Staged};
use crate::app::sector_cache::SectorCache;
use crate::app::{
    load_cached_maps, print_stdout, profile_settings, store_cached_maps, Loaded, RenderArgs, DEFAULT_OUT,
};
use crate::error::{Error, Result};
use crate::profile::{profile_json, table};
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
    if let Some(p) = &args.profile {
        let device = crate::profile::device_json(&r.gpu.info);
        staged.json(p, &profile_json(device, profile_settings(args, &loaded, &r), &r.timings))?;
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
