//! `dirocc sweep`: scenes × environments × methods × settings, each row's
//! per-pass GPU medians and its error against the cached ray-traced
//! reference; CSV, JSON, plots, a Fig. 1-style figure and a markdown
//! report. Resumable: rows already in `rows.jsonl` are not run again.

use super::axes::{rows_for, Setting};
use super::cache::{content_hash, ReferenceCache};
use super::decompose::{decompose, DecomposeOptions, SPECULAR_ROUGHNESS};
use super::metrics::{compare, ErrorStats};
use super::{figures, report};
use crate::app::reference_io::{gbuffer, surfaces_of};
use crate::app::{Loaded, RenderArgs};
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::gpu::{Context, GpuOptions};
use crate::occlusion::{Method, VoxelFilter};
use crate::passes::resolve::OutputQuantity;
use crate::profile::median;
use crate::reference::{progress_bar, trace_image, EnvSampler, ImageEstimate, Reference, SceneRays};
use crate::scene::Scene;
use crate::shaders::Shaders;
use crate::voxel::VoxelMips;
use clap::Args;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// Scenes: `default`, `generated:N` or glTF paths (default: the
    /// default scene and every assets/scenes/*.glb).
    #[arg(long, value_delimiter = ',')]
    pub scenes: Vec<String>,
    /// Environments: names of assets/env/NAME.exr or paths.
    #[arg(long, value_delimiter = ',', default_value = "sky,city")]
    pub envs: Vec<String>,
    #[arg(long, value_delimiter = ',', default_value = "ao,bent-normal,multi")]
    pub methods: Vec<Method>,
    #[arg(long, value_delimiter = ',', default_value = "1,3,15")]
    pub sectors: Vec<usize>,
    #[arg(long, value_delimiter = ',', default_value = "9,24")]
    pub cones: Vec<usize>,
    #[arg(long, value_delimiter = ',', default_value = "128")]
    pub voxels: Vec<u32>,
    #[arg(long = "trace-scales", value_delimiter = ',', default_value = "1,0.25")]
    pub trace_scales: Vec<f32>,
    #[arg(long = "cone-steps", value_delimiter = ',', default_value = "0.25,1")]
    pub cone_steps: Vec<f32>,
    /// `--guard-step` values (0.5: guard-held samples step like the others).
    #[arg(long = "guard-steps", value_delimiter = ',', default_value = "0.5,2")]
    pub guard_steps: Vec<f32>,
    #[arg(long = "densities", value_delimiter = ',', default_value = "0,0.25,1,2")]
    pub densities: Vec<f32>,
    /// Voxel pyramids: every row is run for each (at that pyramid's default
    /// density unless the row varies it).
    #[arg(long = "pyramids", value_enum, value_delimiter = ',', default_values_t = [VoxelMips::default()])]
    pub pyramids: Vec<VoxelMips>,
    #[arg(long = "filters", value_delimiter = ',', default_value = "exact")]
    pub filters: Vec<VoxelFilter>,
    #[arg(long = "sector-maps", value_delimiter = ',', default_value = "32x16,128x64", value_parser = crate::app::parse_size)]
    pub sector_maps: Vec<[u32; 2]>,
    #[arg(long = "max-lights-values", value_delimiter = ',', default_value = "0,2")]
    pub max_lights: Vec<usize>,
    #[arg(long, default_value_t = 320)]
    pub width: u32,
    #[arg(long, default_value_t = 180)]
    pub height: u32,
    /// Frames per row; timings are medians over all but the first (which
    /// voxelizes and prefilters).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(2..=1000))]
    pub frames: u32,
    /// Samples per pixel of the references.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub spp: u32,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also split each scene × environment's default multi error by stage.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub decompose: bool,
    /// Output directory: rows.jsonl, rows.csv, rows.json, *.svg, fig1-*.png, report.md.
    #[arg(long, value_name = "DIR", default_value = "out/sweep")]
    pub out: PathBuf,
    /// Reference cache directory.
    #[arg(long, value_name = "DIR", default_value = "out/reference-cache")]
    pub cache: PathBuf,
    /// Runs only the K-th of N shares of the scene × environment cases
    /// (every N-th, from the K-th), to spread a sweep over machines; each
    /// shard writes its own --out, and --merge joins them.
    #[arg(long, value_name = "K/N", default_value = "1/1", value_parser = super::shard::parse_shard)]
    pub shard: super::shard::Shard,
    /// Renders nothing: joins the --out folders of earlier --shard runs
    /// (their rows.jsonl, cases.jsonl and figures) into one report in --out.
    /// The other flags should be the shards' (the report states them).
    #[arg(long, value_name = "DIR,...", value_delimiter = ',')]
    pub merge: Vec<PathBuf>,
    #[command(flatten)]
    pub gpu: crate::app::DeviceArgs,
}

/// One row of the sweep.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Row {
    pub key: String,
    pub scene: String,
    pub env: String,
    pub method: String,
    pub axis: String,
    pub value: String,
    pub sectors: usize,
    pub cones: usize,
    pub voxels: u32,
    pub trace_scale: f32,
    pub cone_step: f32,
    pub cone_density: f32,
    /// `--voxel-mips` (rows from before it existed are isotropic).
    #[serde(default = "isotropic")]
    pub voxel_mips: String,
    pub voxel_filter: String,
    pub sector_map: String,
    pub max_lights: usize,
    pub lights: usize,
    pub frame_ms: f64,
    pub passes: BTreeMap<String, f64>,
    pub error: ErrorStatsRow,
    pub flip: f64,
}

#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct ErrorStatsRow {
    pub rrmse: f64,
    pub rel_mean_abs: f64,
    pub rel_max_abs: f64,
    pub bias: f64,
    pub pixels: usize,
}

impl From<ErrorStats> for ErrorStatsRow {
    fn from(e: ErrorStats) -> Self {
        ErrorStatsRow {
            rrmse: e.rrmse,
            rel_mean_abs: e.rel_mean_abs,
            rel_max_abs: e.rel_max_abs,
            bias: e.bias,
            pixels: e.pixels,
        }
    }
}

fn isotropic() -> String {
    VoxelMips::Isotropic.name().into()
}

/// What the report shows per scene × environment (one line of
/// `cases.jsonl` each, for `--merge`).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Case {
    pub scene: String,
    pub env: String,
    pub reference_noise: f64,
    pub reference_rays_per_second: f64,
    pub decomposition: Option<String>,
    pub figure: Option<String>,
    /// Wall time of the case (reference, rows, decomposition).
    #[serde(default)]
    pub seconds: f64,
}

fn env_path(name: &str) -> PathBuf {
    let p = PathBuf::from(name);
    if p.extension().is_some() {
        p
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/env").join(format!("{name}.exr"))
    }
}

pub(super) fn default_scenes() -> Vec<String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let mut found: Vec<String> = std::fs::read_dir(&dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|e| e == "glb"))
                .map(|p| p.display().to_string())
                .collect()
        })
        .unwrap_or_default();
    found.sort();
    std::iter::once("default".to_string()).chain(found).collect()
}

pub(super) fn short_name(spec: &str) -> String {
    Path::new(spec).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| spec.to_string())
}

fn grid(args: &SweepArgs) -> Vec<Setting> {
    let mut g = Vec::new();
    g.extend(args.sectors.iter().map(|&v| Setting::Sectors(v)));
    g.extend(args.cones.iter().map(|&v| Setting::Cones(v)));
    g.extend(args.voxels.iter().map(|&v| Setting::Voxels(v)));
    g.extend(args.trace_scales.iter().map(|&v| Setting::TraceScale(v)));
    g.extend(args.cone_steps.iter().map(|&v| Setting::ConeStep(v)));
    g.extend(args.guard_steps.iter().map(|&v| Setting::GuardStep(v)));
    g.extend(args.densities.iter().map(|&v| Setting::Density(v)));
    g.extend(args.filters.iter().map(|&v| Setting::Filter(v)));
    g.extend(args.sector_maps.iter().map(|&v| Setting::SectorMap(v)));
    g.extend(args.max_lights.iter().map(|&v| Setting::MaxLights(v)));
    g
}

/// `SCENE#hash|ENV#hash`: what every key of a case starts with (the
/// files' contents hashed once per case, not once per row).
fn case_id(scene: &str, env: &str) -> String {
    format!("{scene}#{:016x}|{env}#{:016x}", content_hash(scene), content_hash(&env_path(env).display().to_string()))
}

fn row_key(case: &str, a: &RenderArgs) -> String {
    // Isotropic rows keep the keys they had before the pyramid was a setting.
    let pyramid = match a.core.voxel_mips {
        VoxelMips::Isotropic => String::new(),
        other => format!("|{}", other.name()),
    };
    // Rows whose guard-held samples step like the others keep their keys
    // (every row before --guard-step existed).
    let guard =
        if a.frame.guard_step == a.frame.cone_step { String::new() } else { format!("|g{}", a.frame.guard_step) };
    format!(
        "{case}|{}x{}|{}|N{}|K{}|R{}|s{}|step{}|d{}|{:?}|map{}|L{}{pyramid}{guard}",
        a.width,
        a.height,
        a.core.method.name(),
        a.core.sectors,
        a.core.cones,
        a.core.voxels,
        a.frame.trace_scale,
        a.frame.cone_step,
        a.density(),
        a.frame.voxel_filter,
        a.core.sector_map,
        a.core.max_lights
    )
}

pub fn run(args: &SweepArgs) -> Result<()> {
    if !args.merge.is_empty() {
        return super::shard::merge(args);
    }
    let scenes = if args.scenes.is_empty() { default_scenes() } else { args.scenes.clone() };
    let mut base = RenderArgs::default();
    (base.width, base.height) = (args.width, args.height);
    base.frame.output_quantity = OutputQuantity::Irradiance;
    // Every row up front, so the bar knows the total; and every input
    // loaded and every row's settings checked before the first row runs (a
    // bad last scene, map or axis value used to fail after hours of rows).
    let plan = plan(args, &base);
    for (pyramid, method, setting) in &plan {
        check_row(&setting.apply(&with_method(&base, *method, *pyramid)))?;
    }
    let loaded_scenes: Vec<Scene> = scenes
        .iter()
        .map(|s| if s == "default" { Ok(Scene::default_scene()) } else { Ok(Scene::from_spec(s)?) })
        .collect::<Result<_>>()?;
    let envs: Vec<EnvMap> =
        args.envs.iter().map(|e| EnvMap::load_exr(&env_path(e)).map_err(Error::from)).collect::<Result<_>>()?;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::file(&args.out, e))?;
    let gpu = Context::new(&GpuOptions { device: args.gpu.device.clone(), validate: args.gpu.validate })?;
    let started = std::time::Instant::now();
    let ours = (0..scenes.len() * args.envs.len()).filter(|&i| args.shard.takes(i)).count();
    let total = (ours * plan.len()) as u64;
    let mut sweep = Sweep {
        args,
        base,
        plan,
        cache: ReferenceCache { dir: args.cache.clone() },
        log: RowLog::open(&args.out)?,
        bar: progress_bar(total, "sweep [{bar:30}] {pos}/{len} rows, {elapsed} (eta {eta}) {msg}"),
    };
    let mut cases = Vec::new();
    let all = scenes.iter().zip(&loaded_scenes).flat_map(|s| args.envs.iter().zip(&envs).map(move |e| (s, e)));
    for (_, ((scene_spec, scene), (env_name, env))) in all.enumerate().filter(|(i, _)| args.shard.takes(*i)) {
        let case_started = std::time::Instant::now();
        let mut case = sweep.case(&gpu, scene_spec, scene, env_name, env.clone())?;
        case.seconds = case_started.elapsed().as_secs_f64();
        super::shard::record_case(&args.out, &case)?;
        cases.push(case);
    }
    sweep.bar.finish_and_clear();
    if gpu.validation_enabled && gpu.validation_messages() > 0 {
        return Err(Error::Invalid(format!("validation reported {} message(s)", gpu.validation_messages())));
    }
    let rows: Vec<Row> = (sweep.log.rows.into_iter())
        .filter(|r| scenes.iter().any(|s| short_name(s) == r.scene) && args.envs.iter().any(|e| short_name(e) == r.env))
        .collect();
    let device = format!("Vulkan device {}, driver {}", gpu.info.name, gpu.info.driver_info);
    report::write_all(&args.out, &rows, &cases, args, started.elapsed().as_secs_f64(), Some(&device))?;
    let shard = if args.shard.count > 1 { format!(" (shard {}: {ours} case(s))", args.shard) } else { String::new() };
    println!(
        "sweep: {} rows over {} scene(s) × {} env(s){shard} in {:.0} s; wrote {}",
        rows.len(),
        scenes.len(),
        args.envs.len(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

/// One row of every case: the pyramid, the method and the setting it changes.
type PlannedRow = (VoxelMips, Method, Setting);

/// The rows of each case: per pyramid and method, the default and every
/// grid value that renders differently.
fn plan(args: &SweepArgs, base: &RenderArgs) -> Vec<PlannedRow> {
    let grid = grid(args);
    let mut plan = Vec::new();
    for &p in &args.pyramids {
        for &m in &args.methods {
            plan.extend(rows_for(m, &with_method(base, m, p), &grid).into_iter().map(|s| (p, m, s)));
        }
    }
    plan
}

/// The rows run so far (`rows.jsonl`, one JSON row a line), each appended
/// as it finishes: what makes a sweep resumable.
struct RowLog {
    rows: Vec<Row>,
    done: std::collections::HashSet<String>,
    file: std::fs::File,
    path: PathBuf,
}

impl RowLog {
    fn open(out: &Path) -> Result<RowLog> {
        let path = out.join("rows.jsonl");
        let mut text = std::fs::read_to_string(&path).unwrap_or_default();
        if !text.is_empty() && !text.ends_with('\n') {
            // A run killed while writing a row left it torn: drop it (it is
            // run again), or the next row would be glued onto it.
            let kept = text.rfind('\n').map_or(0, |i| i + 1);
            log::warn!("{}: dropping a torn last row ({} bytes)", path.display(), text.len() - kept);
            text.truncate(kept);
            std::fs::write(&path, &text).map_err(|e| Error::file(&path, e))?;
        }
        let rows: Vec<Row> = text.lines().filter_map(|l| serde_json::from_str(l).ok()).collect();
        let done = rows.iter().map(|r| r.key.clone()).collect();
        let file =
            std::fs::OpenOptions::new().create(true).append(true).open(&path).map_err(|e| Error::file(&path, e))?;
        Ok(RowLog { rows, done, file, path })
    }

    /// Appends `row` unless a row of its key was already run.
    fn record(&mut self, row: Row) -> Result<()> {
        if !self.done.contains(&row.key) {
            writeln!(self.file, "{}", serde_json::to_string(&row).expect("row serializes"))
                .map_err(|e| Error::file(&self.path, e))?;
            self.rows.push(row);
        }
        Ok(())
    }
}

/// What every case of a sweep shares.
struct Sweep<'a> {
    args: &'a SweepArgs,
    /// The flags every row starts from (size, irradiance output).
    base: RenderArgs,
    plan: Vec<PlannedRow>,
    cache: ReferenceCache,
    log: RowLog,
    bar: indicatif::ProgressBar,
}

impl Sweep<'_> {
    /// One scene under one environment: its reference, its rows (those not
    /// in the log), its figure and, asked for, its decomposition.
    fn case(
        &mut self,
        gpu: &crate::gpu::Gpu,
        scene_spec: &str,
        scene: &Scene,
        env_name: &str,
        env: EnvMap,
    ) -> Result<Case> {
        let args = self.args;
        let loaded = Loaded::still(gpu.clone(), Shaders::embedded(), scene.clone(), short_name(scene_spec), env);
        let mut scene_args = self.base.clone();
        if scene_spec != "default" {
            scene_args.scene = Some(scene_spec.to_string());
        }
        self.bar.set_message(format!("reference {} / {env_name}", short_name(scene_spec)));
        let case = case_id(scene_spec, env_name);
        let reference = reference_for(&loaded, &scene_args, &self.cache, &case, scene_spec, env_name, args)?;
        let mut images: BTreeMap<String, Vec<[f32; 4]>> = BTreeMap::new();
        // Each method's default renderer, reused by rows that only change
        // what may change between frames (trace scale, step, density,
        // filter): no second voxelization or prefilter.
        let mut renderers: BTreeMap<String, crate::renderer::Renderer> = BTreeMap::new();
        for (pyramid, method, setting) in self.plan.clone() {
            let a = setting.apply(&with_method(&scene_args, method, pyramid));
            let key = row_key(&case, &a);
            self.bar.set_message(format!(
                "{} / {env_name}: {} {} {}={}",
                short_name(scene_spec),
                method.name(),
                pyramid.name(),
                setting.axis(),
                setting.value()
            ));
            // The figure shows the first pyramid's default images.
            let needs_image = setting == Setting::Default && pyramid == args.pyramids[0];
            if self.log.done.contains(&key) && !needs_image {
                self.bar.inc(1);
                continue;
            }
            let made = made_key(&a);
            let mut fresh = None;
            let r = match renderers.get_mut(&made) {
                Some(r) => r,
                None => fresh.insert(loaded.renderer(&a)?),
            };
            let (row, image) = run_row(r, &loaded, &a, setting, args.frames, &reference, &key)?;
            if let (Setting::Default, Some(r)) = (setting, fresh) {
                renderers.insert(made, r);
            }
            if needs_image {
                images.insert(method.name().to_string(), image);
            }
            self.log.record(row)?;
            self.bar.inc(1);
        }
        let tag = format!("{}-{}", short_name(scene_spec), short_name(env_name));
        let figure = figures::fig1(&args.out.join(format!("fig1-{tag}.png")), &reference, &images)?;
        let decomposition = if args.decompose && args.methods.contains(&Method::Multi) {
            self.bar.set_message(format!("decompose {tag}"));
            let mut multi = scene_args.clone();
            multi.core.method = Method::Multi;
            // The sweep's own rows hold the other methods' errors: no baselines here.
            let opts = DecomposeOptions {
                spp: args.spp.min(256),
                seed: args.seed,
                cone_rays: 32,
                baselines: vec![],
                specular_roughness: SPECULAR_ROUGHNESS.to_vec(),
                specular_spp: args.spp.min(256),
            };
            let d = self.bar.suspend(|| decompose(&loaded, &multi, &opts))?;
            Some(format!(
                "{}\nSpecular occlusion (rRMSE, bias) against the traced lobe visibility:\n\n{}",
                d.table(),
                d.specular_table()
            ))
        } else {
            None
        };
        Ok(Case {
            scene: short_name(scene_spec),
            env: short_name(env_name),
            reference_noise: reference.relative_error(),
            reference_rays_per_second: reference.rays_per_second(),
            decomposition,
            figure: figure.map(|p| p.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default()),
            seconds: 0.0,
        })
    }
}

fn reference_for(
    loaded: &Loaded,
    a: &RenderArgs,
    cache: &ReferenceCache,
    case: &str,
    scene: &str,
    env: &str,
    args: &SweepArgs,
) -> Result<ImageEstimate> {
    let cam = loaded.camera(a);
    let key = format!(
        "v1|{case}|{}x{}|eye{:?}|target{:?}|up{:?}|fov{}|spp{}|seed{}",
        a.width,
        a.height,
        cam.eye.to_array(),
        cam.target.to_array(),
        cam.up.to_array(),
        cam.fov_y_deg,
        args.spp,
        args.seed
    );
    if let Some(image) = cache.load(&key) {
        return Ok(image);
    }
    let gb = gbuffer(loaded, a)?;
    let rays = SceneRays::new(&loaded.scene);
    let env_sampler = EnvSampler::new(&loaded.env);
    let label = format!("reference {} / {env}", short_name(scene));
    let image = trace_image(
        &Reference { rays: &rays, env: &env_sampler },
        &surfaces_of(&gb),
        gb.size[0],
        args.spp,
        args.seed,
        &label,
    );
    cache.store(&key, &image)?;
    Ok(image)
}

/// The checks a row's settings must pass that need no device: the flags,
/// the cone set and its sectors, the grid resolution, the tracer's
/// parameters.
fn check_row(a: &RenderArgs) -> Result<()> {
    a.check()?;
    let cones = crate::hemisphere::ConeSet::new(a.core.cones).map_err(Error::Invalid)?;
    let sectors = if a.core.method == Method::Multi { a.core.sectors } else { 1 };
    crate::hemisphere::SectorLayout::new(&cones, sectors).map_err(Error::Invalid)?;
    crate::occlusion_core::settings::check_resolution(a.core.voxels)
        .map_err(|e| Error::Invalid(format!("--voxels {e}")))?;
    crate::occlusion_core::settings::check_max_lights(a.core.max_lights)
        .map_err(|e| Error::Invalid(format!("--max-lights-values {e}")))?;
    a.trace_params().validate().map_err(Error::Invalid)
}

/// What a renderer is made for: rows that agree on it can share one.
fn made_key(a: &RenderArgs) -> String {
    format!("{:?}", a.core)
}

/// `a` with another method and pyramid.
fn with_method(a: &RenderArgs, method: Method, pyramid: VoxelMips) -> RenderArgs {
    let mut a = a.clone();
    (a.core.method, a.core.voxel_mips) = (method, pyramid);
    a
}

fn run_row(
    r: &mut crate::renderer::Renderer,
    loaded: &Loaded,
    a: &RenderArgs,
    setting: Setting,
    frames: u32,
    reference: &ImageEstimate,
    key: &str,
) -> Result<(Row, Vec<[f32; 4]>)> {
    r.settings.frame = a.frame;
    r.wait_all()?;
    let first = r.timings.len();
    for i in 0..frames {
        r.render_frame(i + 1 == frames)?;
    }
    let image = r.read_images()?.hdr;
    r.wait_all()?;
    // The first frame of a new renderer voxelizes and prefilters once;
    // the steady frames follow (one is dropped either way).
    let steady = &r.timings[(first + 1).min(r.timings.len())..];
    let mut passes: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for f in steady {
        for p in &f.passes {
            passes.entry(p.name.clone()).or_default().push(p.gpu_ms);
        }
    }
    let frame_ms = median(&steady.iter().map(|f| f.gpu_total_ms).collect::<Vec<_>>());
    let row = Row {
        key: key.to_string(),
        scene: loaded.scene_name.clone(),
        env: short_name(&loaded.env.name),
        method: a.core.method.name().to_string(),
        axis: setting.axis().to_string(),
        value: setting.value(),
        sectors: if a.core.method == Method::Multi { a.core.sectors } else { 1 },
        cones: a.core.cones,
        voxels: a.core.voxels,
        trace_scale: a.frame.trace_scale,
        cone_step: a.frame.cone_step,
        cone_density: a.density(),
        voxel_mips: a.core.voxel_mips.name().into(),
        voxel_filter: format!("{:?}", a.frame.voxel_filter).to_lowercase(),
        sector_map: a.core.sector_map.to_string(),
        max_lights: a.core.max_lights,
        lights: r.lights().len(),
        frame_ms,
        passes: passes.into_iter().map(|(k, v)| (k, median(&v))).collect(),
        error: compare(&image, &reference.mean).into(),
        flip: figures::flip_mean(&image, &reference.mean, reference.width),
    };
    Ok((row, image))
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A row of scene `s` under env `e` (timings and errors zero).
    pub(in crate::accuracy) fn row(key: &str) -> Row {
        case_row(key, "e")
    }

    pub(in crate::accuracy) fn case_row(key: &str, env: &str) -> Row {
        serde_json::from_value(serde_json::json!({
            "key": key, "scene": "s", "env": env, "method": "ao", "axis": "default", "value": "",
            "sectors": 1, "cones": 15, "voxels": 64, "trace_scale": 0.5, "cone_step": 0.5, "cone_density": 4.0,
            "voxel_filter": "hardware", "sector_map": "64x32", "max_lights": 8, "lights": 0, "frame_ms": 1.0,
            "passes": {}, "error": ErrorStatsRow::default(), "flip": 0.0,
        }))
        .unwrap()
    }

    /// A missing last map or a bad axis value is refused before anything
    /// runs or is written (it used to fail after every earlier row).
    #[test]
    fn bad_inputs_anywhere_are_refused_before_the_first_row() {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            sweep: SweepArgs,
        }
        let out = std::env::temp_dir().join(format!("dirocc-sweep-late-{}", std::process::id()));
        let sky = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/env/sky.exr");
        let late = format!("{sky},/nonexistent/late.exr");
        for (extra, says) in
            [(vec!["--envs", late.as_str()], "late.exr"), (vec!["--envs", sky, "--voxels", "64,100"], "--voxels 100")]
        {
            let mut argv = vec!["sweep", "--scenes", "default", "--out", out.to_str().unwrap()];
            argv.extend(extra);
            let err = run(&Cli::parse_from(argv).sweep).unwrap_err().to_string();
            assert!(err.contains(says), "{err}");
            assert!(!out.exists(), "{} was created before the refusal", out.display());
        }
    }

    /// A run killed mid-write leaves a torn last row: resuming drops it
    /// (its row runs again) instead of gluing the next row onto it, which
    /// left both unreadable.
    #[test]
    fn a_torn_last_row_is_dropped_on_resume() {
        let dir = std::env::temp_dir().join(format!("dirocc-rowlog-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let whole = serde_json::to_string(&row("a")).unwrap();
        let torn = &serde_json::to_string(&row("b")).unwrap()[..40];
        std::fs::write(dir.join("rows.jsonl"), format!("{whole}\n{torn}")).unwrap();
        let mut log = RowLog::open(&dir).unwrap();
        assert_eq!(log.rows.iter().map(|r| r.key.as_str()).collect::<Vec<_>>(), ["a"]);
        log.record(row("c")).unwrap();
        drop(log);
        let text = std::fs::read_to_string(dir.join("rows.jsonl")).unwrap();
        let keys: Vec<String> = text.lines().map(|l| serde_json::from_str::<Row>(l).unwrap().key).collect();
        assert_eq!(keys, ["a", "c"], "{text}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
