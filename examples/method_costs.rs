//! What occlusion costs, per method, in one run: the per-pass GPU medians of
//! `ao`, `bent-normal` and `multi` (N = 1, 3, 5, 15) on the same scene,
//! camera and cones, the ratios multi/ao and multi/bent-normal, and the cost
//! of each extra sector (least-squares slope over N).
//!
//!     cargo run --release --example method_costs -- --scene generated:267000 --frames 20 \
//!         [--width 1280 --height 720] [--side-by-side docs/methods.png] [--json out.json]
//!
//! Every `dirocc render` flag is accepted (`--env`, `--voxels`, `--cones`,
//! `--trace-scale`, ...); `--method` and `--sectors` are set per column.
//! `--light-counts 0,2,8` adds multi columns at `--sectors` N with at most
//! that many lights each, and the cost of each extra light traced.
//! Frame medians skip frame 0, which also voxelizes and prefilters. The
//! columns render in turn, one frame each, so a drift in the machine's
//! speed falls on all of them alike; the ratios are also given frame by
//! frame (column's frame k / ao's frame k: median and quartiles), and the
//! cost of a light as the per-frame slope, which is what to quote on a
//! noisy machine.

use clap::Parser;
use dirocc::app::{Loaded, RenderArgs};
use dirocc::occlusion::Method;
use dirocc::profile::{median, summarize};
use dirocc::renderer::FrameImages;
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    #[command(flatten)]
    render: RenderArgs,
    /// Writes ao | bent-normal | multi (default N) side by side as a PNG.
    #[arg(long, value_name = "PATH")]
    side_by_side: Option<PathBuf>,
    /// Writes every column's per-pass medians and the ratios as JSON.
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// Sector counts of the multi columns.
    #[arg(long, value_delimiter = ',', default_value = "1,3,5,15")]
    multi: Vec<usize>,
    /// `--max-lights` of extra multi columns at `--sectors` N.
    #[arg(long, value_delimiter = ',')]
    light_counts: Vec<usize>,
}

struct Column {
    label: String,
    method: Method,
    sectors: usize,
    /// Set on the `--light-counts` columns.
    max_lights: Option<usize>,
    passes: Vec<(String, f64)>,
    frame_ms: f64,
    /// GPU time of each measured frame (1..), for ratios frame by frame.
    frames: Vec<f64>,
    lights: usize,
    image: FrameImages,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let args = Args::parse();
    if args.render.frames < 2 {
        return Err("--frames must be at least 2 (frame 0 also voxelizes and prefilters)".into());
    }
    let loaded = Loaded::new(&args.render)?;
    let mut configs = vec![(Method::Ao, 1, None), (Method::BentNormal, 1, None)];
    configs.extend(args.multi.iter().map(|&n| (Method::Multi, n, None)));
    configs.extend(args.light_counts.iter().map(|&l| (Method::Multi, args.render.core.sectors, Some(l))));
    // Every column's renderer first, then frame k of each column in turn
    // before frame k + 1 of any: this machine's speed drifts by up to 1.5×
    // within minutes, and in turn every column meets the same drift.
    let mut runs = Vec::new();
    for (method, sectors, max_lights) in configs {
        let mut render = args.render.clone();
        render.core.method = method;
        render.core.sectors = sectors;
        render.core.max_lights = max_lights.unwrap_or(render.core.max_lights);
        let r = loaded.renderer(&render)?;
        let label = match (method, max_lights) {
            (Method::Multi, Some(l)) => format!("N={sectors} L<={l}"),
            (Method::Multi, None) => format!("multi N={sectors}"),
            _ => method.name().to_string(),
        };
        runs.push((label, method, sectors, max_lights, r));
    }
    let frames = args.render.frames;
    eprintln!(
        "{} columns, {frames} frames each at {}x{}, in turn ...",
        runs.len(),
        args.render.width,
        args.render.height
    );
    for i in 0..frames {
        for (_, _, _, _, r) in &mut runs {
            r.render_frame(i + 1 == frames)?;
        }
    }
    let mut columns = Vec::new();
    for (label, method, sectors, max_lights, mut r) in runs {
        let image = r.read_images()?;
        let steady = &r.timings[1..];
        let passes = summarize(steady).into_iter().map(|p| (p.name, p.median_ms)).collect();
        let frames: Vec<f64> = steady.iter().map(|f| f.gpu_total_ms).collect();
        let frame_ms = median(&frames);
        if r.gpu.validation_enabled && r.gpu.validation_messages() > 0 {
            return Err(format!("{label}: {} validation message(s)", r.gpu.validation_messages()).into());
        }
        let lights = r.lights().len();
        columns.push(Column { label, method, sectors, max_lights, passes, frame_ms, frames, lights, image });
    }
    report(&loaded, &args, &columns)?;
    if let Some(path) = &args.side_by_side {
        let default_n = args.render.core.sectors;
        let pick = |m: Method| {
            columns
                .iter()
                .find(|c| c.method == m && c.max_lights.is_none() && (m != Method::Multi || c.sectors == default_n))
        };
        let panels: Vec<&FrameImages> = [Method::Ao, Method::BentNormal, Method::Multi]
            .into_iter()
            .filter_map(|m| pick(m).map(|c| &c.image))
            .collect();
        write_side_by_side(path, &panels)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn report(loaded: &Loaded, args: &Args, columns: &[Column]) -> Result<(), Box<dyn std::error::Error>> {
    let r = &args.render;
    println!(
        "device {} · scene {} ({} triangles) · env {} · {}x{} · voxels {} · cones {} · trace-scale {} · {} frames (medians of frames 1..)",
        loaded.gpu.info.name,
        loaded.scene_name,
        loaded.scene.triangle_count(),
        loaded.env.name,
        r.width,
        r.height,
        r.core.voxels,
        r.core.cones,
        r.frame.trace_scale,
        r.frames
    );
    let mut names: Vec<String> = Vec::new();
    for c in columns {
        for (n, _) in &c.passes {
            if !names.contains(n) {
                names.push(n.clone());
            }
        }
    }
    print!("{:<20}", "pass (median ms)");
    for c in columns {
        print!("{:>13}", c.label);
    }
    println!();
    for n in &names {
        print!("{n:<20}");
        for c in columns {
            match c.passes.iter().find(|(p, _)| p == n) {
                Some((_, ms)) => print!("{ms:>13.3}"),
                None => print!("{:>13}", "-"),
            }
        }
        println!();
    }
    print!("{:<20}", "frame (gpu)");
    for c in columns {
        print!("{:>13.3}", c.frame_ms);
    }
    println!();
    print!("{:<20}", "lights traced");
    for c in columns {
        print!("{:>13}", if c.method == Method::Multi { c.lights } else { 0 });
    }
    println!();
    let frame = |m: Method| columns.iter().find(|c| c.method == m).map(|c| c.frame_ms);
    let (ao, bent) = (frame(Method::Ao).unwrap_or(f64::NAN), frame(Method::BentNormal).unwrap_or(f64::NAN));
    for c in columns.iter().filter(|c| c.method == Method::Multi) {
        println!("{:<14} / ao = {:.3}   / bent-normal = {:.3}", c.label, c.frame_ms / ao, c.frame_ms / bent);
    }
    // The same ratios frame by frame: frame k of every column ran within
    // seconds of the others, so a drift of the machine cancels in each.
    let ao_frames: &[f64] = columns.iter().find(|c| c.method == Method::Ao).map_or(&[], |c| &c.frames);
    if !ao_frames.is_empty() {
        println!("frame by frame (median [25th, 75th percentile] over {} frames):", ao_frames.len());
        for c in columns.iter().filter(|c| c.method != Method::Ao) {
            let ratios: Vec<f64> = c.frames.iter().zip(ao_frames).map(|(m, a)| m / a).collect();
            println!("{:<14} / ao = {}", c.label, spread(&ratios, 3));
        }
    }
    let multi: Vec<&Column> = columns.iter().filter(|c| c.method == Method::Multi && c.max_lights.is_none()).collect();
    let slope = least_squares_slope(&multi, |c| c.sectors as f64);
    if multi.len() >= 2 {
        println!("each extra sector: {:.3} ms ({:.2} % of the ao frame)", slope, 100.0 * slope / ao);
    }
    let by_light: Vec<&Column> = columns.iter().filter(|c| c.max_lights.is_some()).collect();
    let light_slope = least_squares_slope(&by_light, |c| c.lights as f64);
    if light_slope.is_finite() {
        println!("each extra light: {:.3} ms ({:.2} % of the ao frame)", light_slope, 100.0 * light_slope / ao);
        // Frame by frame: the slope over the light columns' frame k, as a
        // share of ao's frame k.
        let shares: Vec<f64> = (0..ao_frames.len())
            .map(|k| 100.0 * frame_slope(&by_light, k, |c| c.lights as f64) / ao_frames[k])
            .collect();
        println!("each extra light, frame by frame: {} % of the ao frame", spread(&shares, 2));
    }
    if let Some(path) = &args.json {
        let cols: Vec<serde_json::Value> = columns
            .iter()
            .map(|c| {
                serde_json::json!({
                    "label": c.label, "method": c.method.name(), "sectors": c.sectors, "frame_median_ms": c.frame_ms,
                    "frames_ms": c.frames,
                    "lights": c.lights, "max_lights": c.max_lights,
                    "passes": c.passes.iter().map(|(n, ms)| serde_json::json!({"name": n, "median_ms": ms})).collect::<Vec<_>>(),
                })
            })
            .collect();
        let json = serde_json::json!({
            "device": loaded.gpu.info.name, "scene": loaded.scene_name, "triangles": loaded.scene.triangle_count(),
            "env": loaded.env.name, "width": r.width, "height": r.height, "frames": r.frames, "voxels": r.core.voxels,
            "cones": r.core.cones, "trace_scale": r.frame.trace_scale, "columns": cols, "ms_per_sector": slope,
            "ms_per_light": light_slope,
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)?;
    }
    Ok(())
}

/// Least-squares slope of the columns' median frame time over `x` (NaN
/// without two distinct x).
fn least_squares_slope(columns: &[&Column], x: impl Fn(&Column) -> f64) -> f64 {
    slope(columns.iter().map(|c| (x(c), c.frame_ms)))
}

/// The same slope over the columns' frame `k` alone.
fn frame_slope(columns: &[&Column], k: usize, x: impl Fn(&Column) -> f64) -> f64 {
    slope(columns.iter().map(|c| (x(c), c.frames[k])))
}

/// "median [25th, 75th]" of `values` with `digits` decimals.
fn spread(values: &[f64], digits: usize) -> String {
    let q = |p: f64| dirocc::profile::percentile(values, p);
    format!("{:.digits$} [{:.digits$}, {:.digits$}]", median(values), q(0.25), q(0.75))
}

fn slope(points: impl Iterator<Item = (f64, f64)>) -> f64 {
    let (xs, ys): (Vec<f64>, Vec<f64>) = points.unzip();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        f64::NAN
    }
}

/// The panels next to each other, written like any render (atomically).
fn write_side_by_side(path: &std::path::Path, panels: &[&FrameImages]) -> Result<(), Box<dyn std::error::Error>> {
    let (w, h) = (panels[0].width as usize, panels[0].height as usize);
    let mut joined =
        FrameImages { width: (w * panels.len()) as u32, height: h as u32, hdr: Vec::new(), display: Vec::new() };
    for y in 0..h {
        for p in panels {
            joined.hdr.extend_from_slice(&p.hdr[y * w..(y + 1) * w]);
            joined.display.extend_from_slice(&p.display[y * w * 4..(y + 1) * w * 4]);
        }
    }
    dirocc::app::output::write_image(path, &joined)?;
    Ok(())
}
