//! The error of a `multi` frame split by stage. One renderer draws the
//! frame at trace scale 1 (capturing its G-buffer, voxels and sector maps)
//! and again at the requested scale; rays then measure, per pixel, the
//! truth and each oracle (`reference::oracle`), and each stage's image is
//! the multi resolve with everything before it exact:
//!
//!   lighting  V_i light-weighted, exact: maps and light caps alone
//!   sectors   V_i cosine-weighted, exact: the multi-irradiance approximation
//!   cones     the K cones' visibility (rays), grouped into sectors
//!   voxels    the same rays against the level-0 voxel grid
//!   tracing   the cone tracer (mips, opacity, filtering) at trace scale 1
//!   upsample  the tracer at the requested scale with the depth-aware upsample

use super::metrics::{compare, ErrorStats};
use crate::app::reference_io::surfaces_of;
use crate::app::{Loaded, RenderArgs};
use crate::env::lights::{extract_up_to, Light};
use crate::error::{Error, Result};
use crate::hemisphere::{ConeSet, SectorLayout};
use crate::occlusion::specular::{bent_cone_specular, sector_specular, Lobe, SectorVisibility};
use crate::occlusion::Method;
use crate::passes::resolve::OutputQuantity;
use crate::reference::oracle::{resolve, Oracles, PixelOracle};
use crate::reference::specular::lobe_truth;
use crate::reference::voxel_rays::VoxelRays;
use crate::reference::{par_pixels, EnvSampler, Estimate, ImageEstimate, Reference, SceneRays, Surface};
use glam::DVec3;

/// The stages, in pipeline order, with what each adds.
pub const STAGES: [(&str, &str); 6] = [
    ("lighting", "sector maps and light caps, with exact light-weighted visibility"),
    ("sectors", "N sectors with exact cosine-weighted visibility (the multi-irradiance approximation)"),
    ("cones", "K cones' ray-traced visibility instead of the sectors' cells"),
    ("voxels", "the same rays against the level-0 voxel grid, from the tracer's lifted start"),
    ("tracing", "cone tracing through the voxel mips (opacity model, step, filter) at trace scale 1"),
    ("upsample", "tracing at the requested trace scale plus the depth-aware upsample"),
];

pub struct StageResult {
    pub name: &'static str,
    pub image: Vec<[f32; 4]>,
    pub error: ErrorStats,
}

pub struct Decomposition {
    pub truth: ImageEstimate,
    pub stages: Vec<StageResult>,
    /// Specular occlusion per roughness (`DecomposeOptions::specular_roughness`).
    pub specular: Vec<SpecularRow>,
    /// The baseline methods' frames (`DecomposeOptions::baselines`) against
    /// the same truth: what multi's error is measured against.
    pub baselines: Vec<(Method, ErrorStats)>,
    pub lights: usize,
    pub seconds: f64,
}

pub struct DecomposeOptions {
    pub spp: u32,
    pub seed: u64,
    /// Rays per cone and per light for the cone and voxel oracles.
    pub cone_rays: u32,
    /// Methods also rendered (at the requested settings, one renderer each)
    /// and scored against the truth, e.g. ao and bent-normal.
    pub baselines: Vec<Method>,
    /// Roughnesses at which specular occlusion is scored (empty: none).
    pub specular_roughness: Vec<f64>,
    /// Lobe directions per pixel and roughness of its truth.
    pub specular_spp: u32,
}

/// Specular occlusion at one roughness: the truth's mean and noise, and
/// each estimate's error against it (`occlusion::specular`), the lobe's
/// visibility taken as gray so `compare`'s luminance is the value itself.
pub struct SpecularRow {
    pub roughness: f64,
    pub truth_mean: f64,
    /// RMS standard error of the truth / its mean.
    pub noise: f64,
    /// The sector estimator with the exact (ray-traced, cosine-weighted)
    /// sector and light visibilities: what the sector model costs alone.
    pub sectors_exact: ErrorStats,
    /// The sector estimator with the tracer's visibilities (trace scale 1).
    pub sectors_traced: ErrorStats,
    /// The bent-cone baseline with the tracer's AO and bent normal.
    pub bent_cone_traced: ErrorStats,
}

/// The roughnesses specular occlusion is scored at unless told otherwise
/// (`decompose --specular-roughness`, the sweep's decompositions).
pub const SPECULAR_ROUGHNESS: [f64; 5] = [0.1, 0.25, 0.5, 0.75, 1.0];

/// One stage's values at a pixel oracle: (estimate, reference) per channel.
type StageOf<'a> = &'a dyn Fn(&PixelOracle) -> (Vec<f64>, Vec<f64>);

pub fn decompose(loaded: &Loaded, args: &RenderArgs, opts: &DecomposeOptions) -> Result<Decomposition> {
    if args.core.method != Method::Multi {
        return Err(Error::Invalid(format!("the decomposition is of method multi, not {}", args.core.method.name())));
    }
    let t0 = std::time::Instant::now();
    let frames = RenderedFrames::of(loaded, args)?;
    let cones = ConeSet::new(args.core.cones).map_err(Error::Invalid)?;
    let layout = SectorLayout::new(&cones, args.core.sectors).map_err(Error::Invalid)?;
    let residual = extract_up_to(&loaded.env, args.core.max_lights).residual;
    let rays = SceneRays::new(&loaded.scene);
    let env = EnvSampler::new(&loaded.env);
    let residual = EnvSampler::new(&residual);
    let capture = &frames.capture;
    let level0 = capture.voxel_levels.first().cloned().unwrap_or_default();
    let voxels = VoxelRays::new(capture.grid, level0);
    let oracles = Oracles {
        reference: Reference { rays: &rays, env: &env },
        residual: &residual,
        cones: &cones,
        layout: &layout,
        lights: &frames.lights,
        voxels: Some((&voxels, frames.trace)),
        cone_rays: opts.cone_rays,
        cells: false,
    };
    let size = frames.gb.size;
    let label = format!("oracles {}x{} @ {} spp", size[0], size[1], opts.spp);
    let (pixels, ray_count, seconds) =
        par_pixels(&frames.surfaces, size[0], opts.seed, &label, |s, rng| oracles.pixel(s, opts.spp, rng));
    let truths: Vec<Option<Estimate>> = pixels.iter().map(|p| p.as_ref().map(|p| p.truth)).collect();
    let truth = ImageEstimate::from_estimates(size[0], &truths, ray_count, seconds);
    let specular = frames.specular_rows(&pixels, &oracles, opts);
    let mut images = frames.oracle_stages(&pixels, &cones, &layout);
    images.push(frames.traced_full);
    images.extend(frames.upsampled);
    let stages = images
        .into_iter()
        .zip(STAGES)
        .map(|(image, (name, _))| StageResult { name, error: compare(&image, &truth.mean), image })
        .collect();
    let baselines = opts
        .baselines
        .iter()
        .map(|&m| Ok((m, compare(&baseline_frame(loaded, args, m)?, &truth.mean))))
        .collect::<Result<_>>()?;
    let seconds = t0.elapsed().as_secs_f64();
    Ok(Decomposition { truth, stages, specular, baselines, lights: frames.lights.len(), seconds })
}

/// One frame of `method` at the requested settings, as irradiance (E/π).
fn baseline_frame(loaded: &Loaded, args: &RenderArgs, method: Method) -> Result<Vec<[f32; 4]>> {
    let mut a = args.clone();
    a.core.method = method;
    a.frame.output_quantity = OutputQuantity::Irradiance;
    a.frame.debug_view = None;
    let mut r = loaded.renderer(&a)?;
    r.render_frame(true)?;
    let hdr = r.read_images()?.hdr;
    check_validation(loaded)?;
    Ok(hdr)
}

fn check_validation(loaded: &Loaded) -> Result<()> {
    if loaded.gpu.validation_enabled && loaded.gpu.validation_messages() > 0 {
        return Err(Error::Invalid(format!("validation reported {} message(s)", loaded.gpu.validation_messages())));
    }
    Ok(())
}

/// What the renderer gives the decomposition: the frame traced at full
/// resolution (captured), the frame at the asked trace scale where it
/// differs, the maps at each covered pixel's normal and the lights.
struct RenderedFrames {
    traced_full: Vec<[f32; 4]>,
    upsampled: Option<Vec<[f32; 4]>>,
    capture: crate::renderer::TraceCapture,
    gb: crate::renderer::GBufferCapture,
    surfaces: Vec<Option<Surface>>,
    /// E_1..E_N (or the classic map's E) per covered pixel.
    maps: Vec<Vec<[f32; 3]>>,
    lights: Vec<Light>,
    trace: crate::occlusion::TraceParams,
    eye: DVec3,
}

impl RenderedFrames {
    fn of(loaded: &Loaded, args: &RenderArgs) -> Result<RenderedFrames> {
        let mut full = args.clone();
        full.frame.trace_scale = 1.0;
        full.frame.output_quantity = OutputQuantity::Irradiance;
        full.frame.debug_view = None;
        let mut r = loaded.renderer(&full)?;
        r.settings.capture = true;
        r.render_frame(true)?;
        let traced_full = r.read_images()?.hdr;
        let capture = r.read_capture()?;
        let gb = r.read_gbuffer()?;
        let surfaces = surfaces_of(&gb);
        let normals: Vec<[f32; 3]> = surfaces.iter().flatten().map(|s| s.normal.as_vec3().to_array()).collect();
        let maps: Vec<Vec<[f32; 3]>> = match r.sample_sector_maps(&loaded.shaders, &normals)? {
            Some(m) => m,
            None => r.sample_irradiance_map(&loaded.shaders, &normals)?.into_iter().map(|e| vec![e]).collect(),
        };
        let lights = r.lights().to_vec();
        // The trace factor may change between frames: no second voxelization or prefilter.
        r.settings.frame.trace_scale = args.frame.trace_scale;
        let upsampled = if r.settings.frame.trace_factor()? != 1 {
            r.render_frame(true)?;
            Some(r.read_images()?.hdr)
        } else {
            None
        };
        check_validation(loaded)?;
        let trace = full.trace_params();
        let eye = r.settings.camera.eye.as_dvec3();
        Ok(RenderedFrames { traced_full, upsampled, capture, gb, surfaces, maps, lights, trace, eye })
    }

    /// The images of the stages the oracles give (`STAGES` up to `voxels`):
    /// each pixel resolved with the maps and lights from one oracle's
    /// sector and light visibilities.
    fn oracle_stages(
        &self,
        pixels: &[Option<PixelOracle>],
        cones: &ConeSet,
        layout: &SectorLayout,
    ) -> Vec<Vec<[f32; 4]>> {
        let light_e = |n: DVec3| -> Vec<DVec3> { self.lights.iter().map(|l| l.irradiance(n)).collect() };
        let stage_image = |v: StageOf| -> Vec<[f32; 4]> {
            let mut covered = 0;
            pixels
                .iter()
                .zip(&self.surfaces)
                .map(|(p, s)| match (p, s) {
                    (Some(p), Some(s)) => {
                        let e_i: Vec<DVec3> =
                            self.maps[covered].iter().map(|e| DVec3::from(e.map(|c| c as f64))).collect();
                        covered += 1;
                        let (sector_v, light_v) = v(p);
                        let x = resolve(&e_i, &sector_v, &light_e(s.normal), &light_v);
                        [x.x as f32, x.y as f32, x.z as f32, 1.0]
                    }
                    _ => [0.0; 4],
                })
                .collect()
        };
        vec![
            stage_image(&|p| (p.sector_lit.clone(), p.lights_tri.clone())),
            stage_image(&|p| (p.sector_cos.clone(), p.lights_tri.clone())),
            stage_image(&|p| (layout.sector_visibility(cones, &p.cones_tri), p.lights_tri.clone())),
            stage_image(&|p| (layout.sector_visibility(cones, &p.cones_vox), p.lights_vox.clone())),
        ]
    }
}

impl RenderedFrames {
    /// Specular occlusion at each of `opts.specular_roughness`: the truth
    /// traced per pixel, and the estimators from the oracles' exact and the
    /// capture's traced visibilities.
    fn specular_rows(&self, pixels: &[Option<PixelOracle>], o: &Oracles, opts: &DecomposeOptions) -> Vec<SpecularRow> {
        let roughness = &opts.specular_roughness;
        if roughness.is_empty() {
            return Vec::new();
        }
        let size = self.gb.size;
        let label = format!("specular truth {}x{} @ {} spp x {}", size[0], size[1], opts.specular_spp, roughness.len());
        let rays = o.reference.rays;
        let (truths, _, _) = par_pixels(&self.surfaces, size[0], opts.seed ^ 0x5bec, &label, |s, rng| {
            lobe_truth(rays, s, self.eye, roughness, opts.specular_spp, rng)
        });
        let caps: Vec<(DVec3, f64)> =
            self.lights.iter().map(|l| (DVec3::from(l.direction).normalize(), l.half_angle().cos())).collect();
        let c = &self.capture;
        let gray = |v: f64| [v as f32, v as f32, v as f32, 1.0];
        roughness
            .iter()
            .enumerate()
            .map(|(k, &r)| {
                let mut images = [(); 4].map(|_| vec![[0.0f32; 4]; self.surfaces.len()]);
                let (mut sum, mut var, mut n) = (0.0, 0.0, 0usize);
                for (i, (s, t)) in self.surfaces.iter().zip(&truths).enumerate() {
                    let (Some(s), Some(t), Some(p)) = (s, t, &pixels[i]) else { continue };
                    let lobe = Lobe { normal: s.normal, view: self.eye - s.position, roughness: r };
                    let at = [i as u32 % size[0], i as u32 / size[0]];
                    let with = |sectors: &[f64], lights: &[f64]| {
                        let lights: Vec<(DVec3, f64, f64)> =
                            caps.iter().zip(lights).map(|(&(d, cos), &v)| (d, cos, v)).collect();
                        let v = SectorVisibility { cones: o.cones, layout: o.layout, sectors, lights: &lights };
                        sector_specular(&lobe, &v)
                    };
                    let traced_sectors: Vec<f64> = (0..c.sectors).map(|j| c.sector(size, j, at) as f64).collect();
                    let traced_lights: Vec<f64> = (0..caps.len() as u32).map(|l| c.light(size, l, at) as f64).collect();
                    let [ao, bx, by, bz] = c.tile(size, 0, at).map(f64::from);
                    images[0][i] = gray(t[k].mean);
                    images[1][i] = gray(with(&p.sector_cos, &p.lights_tri));
                    images[2][i] = gray(with(&traced_sectors, &traced_lights));
                    images[3][i] = gray(bent_cone_specular(&lobe, ao, DVec3::new(bx, by, bz)));
                    sum += t[k].mean;
                    var += t[k].stderr * t[k].stderr;
                    n += 1;
                }
                let mean = sum / n.max(1) as f64;
                SpecularRow {
                    roughness: r,
                    truth_mean: mean,
                    noise: (var / n.max(1) as f64).sqrt() / mean.max(1e-30),
                    sectors_exact: compare(&images[1], &images[0]),
                    sectors_traced: compare(&images[2], &images[0]),
                    bent_cone_traced: compare(&images[3], &images[0]),
                }
            })
            .collect()
    }
}

impl Decomposition {
    /// Specular occlusion's table: per roughness, each estimate's rRMSE
    /// (bias) against the traced lobe visibility.
    pub fn specular_table(&self) -> String {
        let mut out = String::from(
            "| roughness | SO (truth) | noise | sectors, exact V | sectors, traced | bent cone, traced | sectors / bent |\n\
             |---|---|---|---|---|---|---|\n",
        );
        let cell = |e: &ErrorStats| format!("{:.2} % ({:+.2} %)", 100.0 * e.rrmse, 100.0 * e.bias);
        for r in &self.specular {
            out += &format!(
                "| {:.2} | {:.3} | {:.2} % | {} | {} | {} | {:.3} |\n",
                r.roughness,
                r.truth_mean,
                100.0 * r.noise,
                cell(&r.sectors_exact),
                cell(&r.sectors_traced),
                cell(&r.bent_cone_traced),
                r.sectors_traced.rrmse / r.bent_cone_traced.rrmse
            );
        }
        out
    }

    /// A markdown table: each stage's error against the truth and what it adds.
    pub fn table(&self) -> String {
        let mut out =
            String::from("| stage | rRMSE | added | bias | mean abs | what it adds |\n|---|---|---|---|---|---|\n");
        let mut previous = 0.0;
        for s in &self.stages {
            let what = STAGES.iter().find(|(n, _)| *n == s.name).map(|(_, w)| *w).unwrap_or("");
            out += &format!(
                "| {} | {:.2} % | {:+.2} % | {:+.2} % | {:.2} % | {what} |\n",
                s.name,
                100.0 * s.error.rrmse,
                100.0 * (s.error.rrmse - previous),
                100.0 * s.error.bias,
                100.0 * s.error.rel_mean_abs
            );
            previous = s.error.rrmse;
        }
        let final_rrmse = self.stages.last().map_or(f64::NAN, |s| s.error.rrmse);
        for (m, e) in &self.baselines {
            out += &format!(
                "| {} (baseline) | {:.2} % | multi / {0}: {:.3} | {:+.2} % | {:.2} % | the {0} frame at the same settings |\n",
                m.name(),
                100.0 * e.rrmse,
                final_rrmse / e.rrmse,
                100.0 * e.bias,
                100.0 * e.rel_mean_abs
            );
        }
        out + &format!("\nreference noise (RMS stderr / mean): {:.2} %\n", 100.0 * self.truth.relative_error())
    }

    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "noise": self.truth.relative_error(),
            "lights": self.lights,
            "rays": self.truth.rays,
            "trace_seconds": self.truth.seconds,
            "seconds": self.seconds,
            "stages": self.stages.iter().map(|s| serde_json::json!({"name": s.name, "error": s.error})).collect::<Vec<_>>(),
            "baselines": self.baselines.iter().map(|(m, e)| serde_json::json!({"name": m.name(), "error": e})).collect::<Vec<_>>(),
            "specular": self.specular.iter().map(|r| serde_json::json!({
                "roughness": r.roughness,
                "truth_mean": r.truth_mean,
                "noise": r.noise,
                "sectors_exact": r.sectors_exact,
                "sectors_traced": r.sectors_traced,
                "bent_cone_traced": r.bent_cone_traced,
            })).collect::<Vec<_>>(),
        })
    }
}
