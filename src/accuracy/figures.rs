//! The sweep's pictures: a Fig. 1-style strip (ao | bent-normal | multi |
//! reference, then the relative error maps of the three) as PNG, and SVG
//! plots drawn with plotters. Also the FLIP metric, which needs the same
//! display mapping as the strip.

use super::sweep::Row;
use crate::error::{Error, Result};
use crate::reference::{luminance, ImageEstimate};
use glam::DVec3;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn lum(p: &[f32; 4]) -> f64 {
    luminance(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
}

fn mean_lum(truth: &[[f32; 4]]) -> f64 {
    let covered: Vec<f64> = truth.iter().filter(|p| p[3] > 0.0).map(lum).collect();
    (covered.iter().sum::<f64>() / covered.len().max(1) as f64).max(1e-12)
}

/// Linear E/π → sRGB8: exposure so the reference's mean sits at 0.5 before
/// a Reinhard curve (the same mapping for every image of a case).
fn display(p: &[f32; 4], exposure: f64) -> [u8; 3] {
    let srgb = |c: f64| {
        let x = c * exposure;
        let x = x / (1.0 + x);
        let v = if x <= 0.0031308 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 };
        (v.clamp(0.0, 1.0) * 255.0).round() as u8
    };
    if p[3] <= 0.0 {
        return [0, 0, 0];
    }
    [srgb(p[0] as f64), srgb(p[1] as f64), srgb(p[2] as f64)]
}

/// |a − t| / mean(t) on 0..0.5 → black, red, yellow, white.
fn heat(e: f64) -> [u8; 3] {
    let x = (e / 0.5).clamp(0.0, 1.0) * 3.0;
    let c = |v: f64| (v.clamp(0.0, 1.0) * 255.0) as u8;
    [c(x), c(x - 1.0), c(x - 2.0)]
}

/// Mean FLIP error over the reference's covered pixels of two row-major
/// images `width` wide, both shown through the same display mapping.
pub fn flip_mean(test: &[[f32; 4]], truth: &[[f32; 4]], width: u32) -> f64 {
    if width == 0 || !truth.len().is_multiple_of(width as usize) || test.len() != truth.len() {
        return f64::NAN;
    }
    let height = (truth.len() / width as usize) as u32;
    let exposure = 0.5 / mean_lum(truth);
    let to8 = |img: &[[f32; 4]]| -> Vec<u8> { img.iter().flat_map(|p| display(p, exposure)).collect() };
    let reference = nv_flip::FlipImageRgb8::with_data(width, height, &to8(truth));
    let image = nv_flip::FlipImageRgb8::with_data(width, height, &to8(test));
    let error = nv_flip::flip(reference, image, nv_flip::DEFAULT_PIXELS_PER_DEGREE).to_vec();
    let covered: Vec<f64> = error.iter().zip(truth).filter(|(_, t)| t[3] > 0.0).map(|(e, _)| *e as f64).collect();
    covered.iter().sum::<f64>() / covered.len().max(1) as f64
}

/// Writes the strip if the three default images are there.
pub fn fig1(
    path: &Path,
    reference: &ImageEstimate,
    images: &BTreeMap<String, Vec<[f32; 4]>>,
) -> Result<Option<PathBuf>> {
    let order = ["ao", "bent-normal", "multi"];
    let Some(panels) = order.iter().map(|m| images.get(*m)).collect::<Option<Vec<_>>>() else { return Ok(None) };
    let (w, h) = (reference.width as usize, reference.height as usize);
    let truth = &reference.mean;
    let mean = mean_lum(truth);
    let exposure = 0.5 / mean;
    let cols = 4;
    let mut rgb = vec![0u8; cols * w * 2 * h * 3];
    let mut put = |col: usize, row: usize, x: usize, y: usize, c: [u8; 3]| {
        let i = ((row * h + y) * cols * w + col * w + x) * 3;
        rgb[i..i + 3].copy_from_slice(&c);
    };
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            for (col, img) in panels.iter().enumerate() {
                put(col, 0, x, y, display(&img[i], exposure));
                let e = if truth[i][3] > 0.0 { (lum(&img[i]) - lum(&truth[i])).abs() / mean } else { 0.0 };
                put(col, 1, x, y, heat(e));
            }
            put(3, 0, x, y, display(&truth[i], exposure));
            // Under the reference: its own Monte Carlo error, same scale.
            let se = if truth[i][3] > 0.0 { lum(&reference.stderr[i]) / mean } else { 0.0 };
            put(3, 1, x, y, heat(se));
        }
    }
    let size = ((cols * w) as u32, (2 * h) as u32);
    let mut staged = crate::app::output::Staged::new();
    staged.write(path, |tmp| write_rgb_png(tmp, size, &rgb))?;
    staged.commit()?;
    Ok(Some(path.to_path_buf()))
}

/// Rows not dominated in (frame time, rRMSE) by another row of the same method.
pub fn pareto<'a>(rows: &[&'a Row]) -> Vec<&'a Row> {
    let mut front: Vec<&Row> = rows
        .iter()
        .copied()
        .filter(|r| {
            !rows.iter().any(|o| {
                o.frame_ms <= r.frame_ms
                    && o.error.rrmse <= r.error.rrmse
                    && (o.frame_ms < r.frame_ms || o.error.rrmse < r.error.rrmse)
            })
        })
        .collect();
    front.sort_by(|a, b| a.frame_ms.total_cmp(&b.frame_ms));
    front
}

const METHOD_COLOURS: [(&str, RGBColor); 3] =
    [("ao", RGBColor(230, 120, 30)), ("bent-normal", RGBColor(40, 140, 60)), ("multi", RGBColor(40, 80, 200))];

fn svg_error<E: std::fmt::Debug>(path: &Path) -> impl Fn(E) -> Error + '_ {
    move |e| Error::file(path, format!("{e:?}"))
}

fn write_rgb_png(path: &Path, (w, h): (u32, u32), rgb: &[u8]) -> std::result::Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(rgb).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())
}

/// Error (rRMSE %) against frame GPU time, every row of one case, with each
/// method's Pareto front.
pub fn pareto_plot(path: &Path, title: &str, rows: &[&Row]) -> Result<()> {
    let err = svg_error(path);
    let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let x_max = rows.iter().map(|r| r.frame_ms).fold(1e-3, f64::max) * 1.1;
    let y_max = rows.iter().map(|r| 100.0 * r.error.rrmse).fold(1e-3, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .x_desc("frame GPU time (ms, median)")
        .y_desc("rRMSE vs reference (%)")
        .draw()
        .map_err(&err)?;
    for (method, colour) in METHOD_COLOURS {
        let mine: Vec<&Row> = rows.iter().copied().filter(|r| r.method == method).collect();
        if mine.is_empty() {
            continue;
        }
        chart
            .draw_series(mine.iter().map(|r| Circle::new((r.frame_ms, 100.0 * r.error.rrmse), 4, colour.filled())))
            .map_err(&err)?
            .label(method)
            .legend(move |(x, y)| Circle::new((x, y), 4, colour.filled()));
        let front: Vec<(f64, f64)> = pareto(&mine).iter().map(|r| (r.frame_ms, 100.0 * r.error.rrmse)).collect();
        chart.draw_series(LineSeries::new(front, colour.stroke_width(2))).map_err(&err)?;
    }
    chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.8)).draw().map_err(&err)?;
    root.present().map_err(&err)?;
    Ok(())
}

/// One line per case of `value(row)` against N, from the multi rows of
/// `pyramid` that vary N (and the default).
pub fn versus_n(path: &Path, y_desc: &str, rows: &[Row], pyramid: &str, value: fn(&Row) -> f64) -> Result<()> {
    let err = svg_error(path);
    let mut cases: BTreeMap<(String, String), Vec<(f64, f64)>> = BTreeMap::new();
    for r in rows
        .iter()
        .filter(|r| r.method == "multi" && r.voxel_mips == pyramid && (r.axis == "sectors" || r.axis == "default"))
    {
        cases.entry((r.scene.clone(), r.env.clone())).or_default().push((r.sectors as f64, value(r)));
    }
    let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let x_max = cases.values().flatten().map(|p| p.0).fold(1.0, f64::max) + 1.0;
    let y_max = cases.values().flatten().map(|p| p.1).fold(1e-3, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)
        .map_err(&err)?;
    chart.configure_mesh().x_desc("sectors N").y_desc(y_desc).draw().map_err(&err)?;
    for (i, ((scene, env), mut points)) in cases.into_iter().enumerate() {
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let colour = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
            .map_err(&err)?
            .label(format!("{scene} / {env}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour));
        chart.draw_series(points.into_iter().map(|p| Circle::new(p, 3, colour.filled()))).map_err(&err)?;
    }
    chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.8)).draw().map_err(&err)?;
    root.present().map_err(&err)?;
    Ok(())
}
