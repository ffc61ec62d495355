//! `dirocc reference`: the ray-traced ground truth of a render. The GPU
//! draws the G-buffer with the same scene, camera and size as `render`, and
//! every covered pixel is then integrated on the CPU against the triangles
//! (see `reference`). Writes E/π as linear EXR, its per-pixel standard
//! error beside it, and a JSON summary.

use crate::app::output::create_default_folder;
use crate::app::output::{check_outputs, ImageFormat, Staged};
use crate::app::reference_io::{gbuffer, sibling, surfaces_of, write_reference};
use crate::app::{Loaded, RenderArgs, DEFAULT_OUT};
use crate::error::{Error, Result};
use crate::reference::{trace_image, EnvSampler, ImageEstimate, Reference, SceneRays};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Where `dirocc reference` writes when `--out` is left at the render default.
pub const DEFAULT_REFERENCE_OUT: &str = "out/reference.exr";

#[derive(Args, Debug, Clone)]
pub struct ReferenceArgs {
    /// Samples per pixel; each is one environment and one cosine ray,
    /// combined by multiple importance sampling.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub spp: u32,
    /// Seed of the per-pixel random streams (same seed, same image).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Scene, environment, camera and size as for `render`; `--out` must be
    /// .exr (default out/reference.exr). Beside it: NAME.stderr.exr and NAME.json.
    #[command(flatten)]
    pub render: RenderArgs,
}

pub fn run(args: &ReferenceArgs) -> Result<()> {
    let mut render = args.render.clone();
    if render.out == Path::new(DEFAULT_OUT) {
        render.out = PathBuf::from(DEFAULT_REFERENCE_OUT);
    }
    let out = render.out.clone();
    if ImageFormat::from_path(&out)? != ImageFormat::Exr {
        return Err(Error::file(&out, "the reference is linear irradiance: --out must end in .exr"));
    }
    create_default_folder(&out, DEFAULT_REFERENCE_OUT)?;
    let (stderr_out, json_out) = (sibling(&out, "stderr.exr"), sibling(&out, "json"));
    check_outputs(&[("--out", &out), ("the --out standard error", &stderr_out), ("the --out summary", &json_out)])?;
    let loaded = Loaded::new(&render)?;
    let gb = gbuffer(&loaded, &render)?;
    if loaded.gpu.validation_enabled && loaded.gpu.validation_messages() > 0 {
        return Err(Error::Invalid(format!("validation reported {} message(s)", loaded.gpu.validation_messages())));
    }
    let t0 = Instant::now();
    let rays = SceneRays::new(&loaded.scene);
    let build_s = t0.elapsed().as_secs_f64();
    let env = EnvSampler::new(&loaded.env);
    let surfaces = surfaces_of(&gb);
    let reference = Reference { rays: &rays, env: &env };
    let label = format!("reference {}x{} @ {} spp", gb.size[0], gb.size[1], args.spp);
    let image = trace_image(&reference, &surfaces, gb.size[0], args.spp, args.seed, &label);
    let mut staged = Staged::new();
    write_reference(&mut staged, &out, &image)?;
    staged.json(&json_out, &summary(args, &render, &loaded, &image, build_s))?;
    staged.commit()?;
    println!(
        "reference: {} pixels on geometry, {} spp, {} triangles (BVH {:.2} s)",
        surfaces.iter().flatten().count(),
        args.spp,
        rays.triangle_count,
        build_s
    );
    println!(
        "traced {} rays in {:.2} s: {:.2} Mrays/s on {} threads; MC error (RMS stderr / mean, luminance) {:.3} %",
        image.rays,
        image.seconds,
        image.rays_per_second() / 1e6,
        rayon::current_num_threads(),
        100.0 * image.relative_error()
    );
    println!("wrote {} (E/π), {} and {}", out.display(), stderr_out.display(), json_out.display());
    Ok(())
}

fn summary(
    args: &ReferenceArgs,
    render: &RenderArgs,
    loaded: &Loaded,
    image: &ImageEstimate,
    build_s: f64,
) -> serde_json::Value {
    let cam = loaded.camera(render);
    serde_json::json!({
        "quantity": "irradiance / pi (white Lambertian, direct light, exact visibility)",
        "scene": loaded.scene_name, "env": loaded.env.name,
        "width": image.width, "height": image.height,
        "camera": {"eye": cam.eye.to_array(), "target": cam.target.to_array(), "up": cam.up.to_array(), "fov_y_deg": cam.fov_y_deg},
        "spp": args.spp, "seed": args.seed,
        "rays": image.rays, "seconds": image.seconds, "rays_per_second": image.rays_per_second(),
        "threads": rayon::current_num_threads(), "bvh_build_seconds": build_s,
        "relative_mc_error": image.relative_error(),
    })
}
