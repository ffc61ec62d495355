//! The sweep's files: rows as CSV and JSON, the plots, and a markdown
//! report that reads top-down: the bar, then each case (figure, error by
//! stage, every row with its Pareto membership), then N.

use super::figures::{pareto, pareto_plot, versus_n};
use super::sweep::{Case, Row, SweepArgs};
use crate::app::output::Staged;
use crate::error::Result;
use std::fmt::Write as _;
use std::path::Path;

const PASS_COLUMNS: [&str; 6] = ["gbuffer", "gbuffer_downsample", "cone_trace", "upsample", "resolve", "tonemap"];

fn csv(rows: &[Row]) -> String {
    let mut out = String::from(
        "scene,env,method,axis,value,sectors,cones,voxels,trace_scale,cone_step,cone_density,voxel_mips,voxel_filter,sector_map,max_lights,lights,frame_ms",
    );
    for p in PASS_COLUMNS {
        out += &format!(",{p}_ms");
    }
    out += ",rrmse,rel_mean_abs,rel_max_abs,bias,flip,pixels\n";
    for r in rows {
        let _ = write!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.3}",
            r.scene,
            r.env,
            r.method,
            r.axis,
            r.value,
            r.sectors,
            r.cones,
            r.voxels,
            r.trace_scale,
            r.cone_step,
            r.cone_density,
            r.voxel_mips,
            r.voxel_filter,
            r.sector_map,
            r.max_lights,
            r.lights,
            r.frame_ms
        );
        for p in PASS_COLUMNS {
            let _ = write!(out, ",{}", r.passes.get(p).map(|v| format!("{v:.3}")).unwrap_or_default());
        }
        let e = &r.error;
        let _ = writeln!(
            out,
            ",{:.5},{:.5},{:.5},{:.5},{:.5},{}",
            e.rrmse, e.rel_mean_abs, e.rel_max_abs, e.bias, r.flip, e.pixels
        );
    }
    out
}

/// rRMSE per case, method and σ for each pyramid swept (the rows at each
/// pyramid's default density and those varying `cone_density`), with each
/// pyramid's best σ marked.
fn pyramids_table(rows: &[Row], cases: &[Case]) -> String {
    let mut md =
        String::from("## Voxel pyramids across σ (rRMSE; ● = the pyramid's best σ for that case and method)\n\n");
    md += "| case | method | pyramid | σ: rRMSE … | cone_trace ms at the default |\n|---|---|---|---|---|\n";
    for c in cases {
        for method in ["ao", "bent-normal", "multi"] {
            for pyramid in ["isotropic", "anisotropic"] {
                let mut of: Vec<&Row> = rows
                    .iter()
                    .filter(|r| r.scene == c.scene && r.env == c.env && r.method == method && r.voxel_mips == pyramid)
                    .filter(|r| r.axis == "default" || r.axis == "cone_density")
                    .collect();
                if of.is_empty() {
                    continue;
                }
                of.sort_by(|a, b| a.cone_density.total_cmp(&b.cone_density));
                of.dedup_by(|a, b| a.cone_density == b.cone_density);
                let best = of.iter().map(|r| r.error.rrmse).fold(f64::INFINITY, f64::min);
                let cells: Vec<String> = of
                    .iter()
                    .map(|r| {
                        let mark = if r.error.rrmse == best { " ●" } else { "" };
                        format!("{}: {:.2} %{mark}", r.cone_density, 100.0 * r.error.rrmse)
                    })
                    .collect();
                let time = of.iter().find(|r| r.axis == "default").and_then(|r| r.passes.get("cone_trace"));
                let _ = writeln!(
                    md,
                    "| {} / {} | {method} | {pyramid} | {} | {} |",
                    c.scene,
                    c.env,
                    cells.join(", "),
                    time.map_or("—".into(), |t| format!("{t:.1}"))
                );
            }
        }
    }
    md + "\n"
}

fn setting(r: &Row) -> String {
    let what = if r.axis == "default" { "defaults".into() } else { format!("{} = {}", r.axis, r.value) };
    match r.voxel_mips.as_str() {
        "isotropic" => what,
        pyramid => format!("{pyramid}: {what}"),
    }
}

/// Writes the tables and the report, committed together (the SVG plots are
/// written by plotters as they are drawn).
/// `device` names the device that measured every row; `None` for a merge of
/// shards, whose rows each came from their shard's device.
pub fn write_all(
    out: &Path,
    rows: &[Row],
    cases: &[Case],
    args: &SweepArgs,
    seconds: f64,
    device: Option<&str>,
) -> Result<()> {
    let mut staged = Staged::new();
    staged.bytes(&out.join("rows.csv"), csv(rows).as_bytes())?;
    staged.bytes(&out.join("rows.json"), serde_json::to_string_pretty(rows).expect("rows serialize").as_bytes())?;
    // The figures and the bar are read at the first pyramid swept (rows.jsonl
    // may also hold rows of other pyramids from earlier runs).
    let first = args.pyramids.first().map_or(crate::voxel::VoxelMips::default().name(), |p| p.name());
    versus_n(&out.join("error-vs-n.svg"), "rRMSE vs reference", rows, first, |r| r.error.rrmse)?;
    versus_n(&out.join("time-vs-n.svg"), "frame GPU ms (median)", rows, first, |r| r.frame_ms)?;

    let mut md = String::from("# Accuracy sweep\n\n");
    let p = crate::provenance::provenance_json();
    let date = p["date_utc"].as_str().unwrap_or("?").get(..10).unwrap_or("?").to_string();
    let commit = match crate::provenance::GIT_DIRTY {
        "true" => format!("{} with changes", crate::provenance::GIT_COMMIT),
        _ => crate::provenance::GIT_COMMIT.to_string(),
    };
    let _ = writeln!(
        md,
        "Measured at `{commit}` on {date}: {} threads, {}; {}.\n",
        crate::provenance::cpu_threads(),
        crate::provenance::cpu_model(),
        device.unwrap_or("merged from shards, each measured on its own device (their reports say which)")
    );
    let _ = writeln!(
        md,
        "Written by `dirocc sweep` ({}×{}, {} frames per row, references at {} spp) in {:.0} s. \
         Errors are on luminance over the pixels with geometry, against the ray-traced reference \
         (`dirocc reference`): rRMSE = √mean((a − t)²) / mean(t); bias = mean(a)/mean(t) − 1; \
         FLIP = mean FLIP error of both images through the same display mapping. Times are GPU \
         timestamps, medians over the frames after the first, on the device that ran the sweep; \
         compare them as ratios.\n",
        args.width, args.height, args.frames, args.spp, seconds
    );
    md += &bar_table(rows, cases, first);
    if args.pyramids.len() > 1 {
        md += &pyramids_table(rows, cases);
    }
    for c in cases {
        md += &case_section(out, rows, c)?;
    }
    md += "## N\n\n![rRMSE vs N](error-vs-n.svg)\n\n![frame time vs N](time-vs-n.svg)\n";
    staged.bytes(&out.join("report.md"), md.as_bytes())?;
    staged.commit()
}

/// The bar, per case: the default multi, ao and bent-normal rows of the
/// `first` pyramid, their ratios, and whether multi meets it.
fn bar_table(rows: &[Row], cases: &[Case], first: &str) -> String {
    let mut md =
        String::from("## The bar: multi N ≥ 5 at ≤ 0.5× bent-normal and ≤ 0.33× ao rRMSE, at ≤ 1.05× ao GPU time\n\n");
    md += "| case | multi rRMSE | ao | bent-normal | multi/ao | multi/bent | time multi/ao | met |\n|---|---|---|---|---|---|---|---|\n";
    for c in cases {
        let pick = |m: &str| {
            rows.iter().find(|r| {
                r.scene == c.scene && r.env == c.env && r.method == m && r.axis == "default" && r.voxel_mips == first
            })
        };
        if let (Some(m), Some(a), Some(b)) = (pick("multi"), pick("ao"), pick("bent-normal")) {
            let (ra, rb, t) = (m.error.rrmse / a.error.rrmse, m.error.rrmse / b.error.rrmse, m.frame_ms / a.frame_ms);
            let met = m.sectors >= 5 && ra <= 0.33 && rb <= 0.5 && t <= 1.05;
            let _ = writeln!(
                md,
                "| {} / {} | {:.2} % | {:.2} % | {:.2} % | {ra:.2} | {rb:.2} | {t:.3} | {} |",
                c.scene,
                c.env,
                100.0 * m.error.rrmse,
                100.0 * a.error.rrmse,
                100.0 * b.error.rrmse,
                if met { "yes" } else { "no" }
            );
        }
    }
    md + "\n"
}

/// One case's section: its Pareto plot (written here), reference noise,
/// figure, error by stage, and every row of the case.
fn case_section(out: &Path, rows: &[Row], c: &Case) -> Result<String> {
    let mine: Vec<&Row> = rows.iter().filter(|r| r.scene == c.scene && r.env == c.env).collect();
    let tag = format!("{}-{}", c.scene, c.env);
    pareto_plot(&out.join(format!("pareto-{tag}.svg")), &format!("{} / {}", c.scene, c.env), &mine)?;
    let mut md = String::new();
    let _ = writeln!(md, "## {} / {}\n", c.scene, c.env);
    let _ = writeln!(
        md,
        "Reference noise (RMS standard error / mean): {:.2} %; {:.2} Mrays/s.\n",
        100.0 * c.reference_noise,
        c.reference_rays_per_second / 1e6
    );
    if let Some(f) = &c.figure {
        let _ = writeln!(md, "![ao | bent-normal | multi | reference, and below each its error |a − t| / mean(t) on 0..0.5 (under the reference: its standard error)]({f})\n");
    }
    let _ = writeln!(md, "![error vs time](pareto-{tag}.svg)\n");
    if let Some(d) = &c.decomposition {
        md += "Error of the default multi frame by stage (each row: everything before it exact):\n\n";
        md += d;
        md += "\n";
    }
    md += &rows_table(&mine);
    Ok(md + "\n")
}

/// Every row of a case by method, each marked if on its method's Pareto front.
fn rows_table(mine: &[&Row]) -> String {
    let mut md = String::from(
        "| method | setting | frame ms | cone_trace ms | rRMSE | bias | FLIP | Pareto |\n|---|---|---|---|---|---|---|---|\n",
    );
    for method in ["ao", "bent-normal", "multi"] {
        let of: Vec<&Row> = mine.iter().copied().filter(|r| r.method == method).collect();
        let front = pareto(&of);
        for r in &of {
            let on = front.iter().any(|f| f.key == r.key);
            let _ = writeln!(
                md,
                "| {method} | {} | {:.1} | {} | {:.2} % | {:+.2} % | {:.4} | {} |",
                setting(r),
                r.frame_ms,
                r.passes.get("cone_trace").map(|v| format!("{v:.1}")).unwrap_or_else(|| "—".into()),
                100.0 * r.error.rrmse,
                100.0 * r.error.bias,
                r.flip,
                if on { "●" } else { "" }
            );
        }
    }
    md
}
