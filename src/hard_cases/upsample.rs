//! The depth-aware upsample (`upsample.comp`) at depth edges and on
//! features one pixel wide: it never invents a value (each full pixel's
//! visibility lies within its 2×2 trace samples'), and where one sample
//! alone matches the pixel's depth it takes that sample's value.

use super::traced::{render, settings, Traced};
use super::{Case, Check, Ctx};
use crate::env::EnvMap;
use crate::error::Result;
use crate::occlusion::upsample_twin::{upsample_pixel, UpsampleInputs};
use crate::occlusion::Method;
use crate::passes::upsample::DEPTH_SIGMA;
use crate::scene::procedural::{box_mesh, Facing};
use crate::scene::{Instance, Scene};
use glam::{DVec3, Mat4, Vec3};

const AREA: &str = "upsample";
const SIZE: [u32; 2] = [160, 90];
/// Pole centres (x; all at z = 1.9) and half-width: a few millimetres,
/// under a full-resolution pixel from the camera.
const POLES: [f32; 5] = [-0.6, -0.25, 0.1, 0.45, 0.8];
const POLE_HALF: f32 = 0.004;
const POLE_Z: f32 = 1.9;
/// Geometry pixels × tiles the twin is compared at: measured 17 596, less
/// a tenth.
const MIN_COMPARED: f64 = 15_800.0;
/// The store rounds to a snorm16 step (1/32767) either way (Vulkan lets the
/// conversion round to a neighbour), and the f32 blend of four taps adds
/// ~1e-6: 4e-5. Measured 1.53e-5, half a step: the nearest step.
const VISIBILITY_BOUND: f64 = 4e-5;
/// The bent normal is renormalized after the blend (f32): the same.
const BENT_BOUND: f64 = 4e-5;

pub fn cases() -> Vec<Case> {
    vec![
        Case::new(AREA, "depth edges", |c| Ok(stats(c)?.edges.clone())),
        Case::new(AREA, "one-pixel features (poles)", |c| Ok(stats(c)?.poles.clone())),
        Case::new(AREA, "every pixel against the f64 twin", |c| Ok(stats(c)?.twin.clone())),
    ]
}

/// The default scene with thin poles planted through its floor.
fn scene() -> Scene {
    let mut scene = Scene::default_scene();
    for x in POLES {
        let pole = box_mesh("pole", Vec3::new(0.0, 0.4, 0.0), Vec3::new(POLE_HALF, 0.5, POLE_HALF), Facing::Outward);
        scene.instances.push(Instance {
            name: "pole".into(),
            mesh: scene.meshes.len(),
            transform: Mat4::from_translation(Vec3::new(x, 0.0, POLE_Z)),
            base_color: [1.0; 4],
        });
        scene.meshes.push(pole);
    }
    scene
}

struct Stats {
    edges: Vec<Check>,
    poles: Vec<Check>,
    twin: Vec<Check>,
}

fn stats(ctx: &Ctx) -> Result<std::rc::Rc<Stats>> {
    ctx.shared("upsample frame", || {
        let mut s = settings(SIZE, Vec3::new(2.8, 2.3, 4.4), Vec3::new(0.0, 0.45, 0.2), 64);
        s.core.method = Method::Ao;
        s.core.sectors = 1;
        let t = render(ctx, &scene(), &EnvMap::constant(64, 32, [1.0; 3]), s)?;
        Ok(measure(&t))
    })
}

/// Per pixel class, the worst excess outside the taps' range and the worst
/// difference from the single depth-matching tap.
#[derive(Default)]
struct Worst {
    pixels: usize,
    outside: f64,
    single: usize,
    from_match: f64,
}

fn measure(t: &Traced) -> Stats {
    let c = &t.capture;
    let eye = t.settings.camera.eye.as_dvec3();
    let on_pole = |p: DVec3| {
        POLES.iter().any(|&x| (p.x - x as f64).abs() <= 1.5 * POLE_HALF as f64)
            && (p.z - POLE_Z as f64).abs() <= 1.5 * POLE_HALF as f64
    };
    let (mut edges, mut poles) = (Worst::default(), Worst::default());
    let mut background_not_one = 0;
    for y in 0..SIZE[1] {
        for x in 0..SIZE[0] {
            let i = (y * SIZE[0] + x) as usize;
            let v = c.tile(SIZE, 0, [x, y])[0] as f64;
            if t.images.hdr[i][3] == 0.0 {
                background_not_one += (v != 1.0) as usize;
                continue;
            }
            // The four trace samples of the bilinear footprint (factor 2).
            let u = [(x as f64 + 0.5) / 2.0 - 0.5, (y as f64 + 0.5) / 2.0 - 0.5];
            let taps: Vec<(f64, f64)> = (0..4)
                .filter_map(|o| {
                    let s = [
                        (u[0].floor() as i64 + (o & 1)).clamp(0, c.trace_size[0] as i64 - 1) as u32,
                        (u[1].floor() as i64 + (o >> 1)).clamp(0, c.trace_size[1] as i64 - 1) as u32,
                    ];
                    c.trace_point(s).map(|(p, _)| ((p - eye).length(), c.trace_tile(0, s)[0] as f64))
                })
                .collect();
            let q = c.position[i];
            let p = DVec3::new(q[0] as f64, q[1] as f64, q[2] as f64);
            let d = (p - eye).length();
            let w = if on_pole(p) { &mut poles } else { &mut edges };
            let is_edge = taps.iter().any(|t| (t.0 - d).abs() > 0.2 * d);
            if !is_edge && !on_pole(p) {
                continue;
            }
            w.pixels += 1;
            let lo = taps.iter().map(|t| t.1).fold(f64::MAX, f64::min);
            let hi = taps.iter().map(|t| t.1).fold(f64::MIN, f64::max);
            // No geometry tap at all counts as outside by the whole range.
            w.outside = w.outside.max(if taps.is_empty() { 1.0 } else { (lo - v).max(v - hi).max(0.0) });
            let matching: Vec<&(f64, f64)> = taps.iter().filter(|t| (t.0 - d).abs() < 0.01 * d).collect();
            let others_far = taps.iter().all(|t| (t.0 - d).abs() < 0.01 * d || (t.0 - d).abs() > 0.2 * d);
            if matching.len() == 1 && others_far {
                w.single += 1;
                w.from_match = w.from_match.max((v - matching[0].1).abs());
            }
        }
    }
    let checks = |w: &Worst, what: &str, min_pixels: f64, min_single: f64| {
        vec![
            t.finite.clone(),
            Check::at_least(format!("{what} pixels"), w.pixels as f64, min_pixels),
            // Measured 0 beyond the range. A convex blend of the taps stays
            // within them in exact arithmetic; the f32 blend and the snorm16
            // store's rounding to a neighbouring step: `VISIBILITY_BOUND`.
            Check::at_most("worst excess outside the 2×2 taps' range", w.outside, VISIBILITY_BOUND),
            Check::at_least("pixels matching one tap's depth alone", w.single as f64, min_single),
            // Measured 0 (the tap's value is taken whole: the other taps'
            // depth weights vanish in f32). What remains is the f32 blend
            // and the store's rounding of an already-snorm value, the same
            // `VISIBILITY_BOUND` (it replaces the 2e-3 tests/occlusion.rs
            // held before the move).
            Check::at_most("worst |V − that tap's V|", w.from_match, VISIBILITY_BOUND),
        ]
    };
    // Pixel counts: measured 394 edge and 34 pole pixels (13 and 2 matching
    // one tap alone), less 30 %.
    let mut edges = checks(&edges, "depth-edge", 275.0, 9.0);
    edges.push(Check::at_most("background pixels with V ≠ 1", background_not_one as f64, 0.0));
    Stats { edges, poles: checks(&poles, "pole", 24.0, 1.0), twin: against_twin(t) }
}

/// Every pixel and every tile against `upsample_twin` on the captured
/// inputs, but those where f32 may have decided a threshold the other way.
fn against_twin(t: &Traced) -> Vec<Check> {
    let c = &t.capture;
    let (full, low) = ((SIZE[0] * SIZE[1]) as usize, (c.trace_size[0] * c.trace_size[1]) as usize);
    let tiles = c.trace_visibility.len() / low;
    let (mut compared, mut near, mut background, mut worst, mut worst_bent) = (0usize, 0usize, 0usize, 0f64, 0f64);
    for k in 0..tiles {
        let inputs = UpsampleInputs {
            size: SIZE,
            position: &c.position,
            normal: &t.normal,
            trace_size: c.trace_size,
            trace_position: &c.trace_position,
            trace_normal: &c.trace_normal,
            trace_values: &c.trace_visibility[k * low..(k + 1) * low],
            factor: SIZE[0] / c.trace_size[0],
            eye: t.settings.camera.eye.as_dvec3(),
            depth_sigma: DEPTH_SIGMA as f64,
            bent_normal: k == 0,
        };
        for y in 0..SIZE[1] {
            for x in 0..SIZE[0] {
                let gpu = c.visibility[k * full + (y * SIZE[0] + x) as usize];
                let Some(twin) = upsample_pixel(&inputs, [x, y]) else {
                    background += gpu.iter().any(|&v| v != 1.0) as usize;
                    continue;
                };
                if twin.near_a_decision {
                    near += 1;
                    continue;
                }
                compared += 1;
                for (ch, (&g, &w)) in gpu.iter().zip(&twin.value).enumerate() {
                    let d = (g as f64 - w).abs();
                    match (k, ch) {
                        (0, 1..) => worst_bent = worst_bent.max(d),
                        _ => worst = worst.max(d),
                    }
                }
            }
        }
    }
    vec![
        t.finite.clone(),
        Check::at_least("geometry pixels compared, all tiles", compared as f64, MIN_COMPARED),
        // Measured 0 of 17 596. The skip is the twin's own call on the
        // captured inputs, so 0 is what lavapipe gives; another driver's
        // G-buffer rounding may put a few pixels within the twin's margin of
        // a threshold. Bound 0.1 % of the compared (≈ 18 pixels; was 1 %):
        // enough for those, too few for a skip that hides a region.
        Check::at_most("pixels skipped near a threshold", near as f64, 0.001 * compared as f64),
        Check::at_most("background pixels with a value ≠ 1", background as f64, 0.0),
        Check::at_most("worst |GPU − twin| (AO, sectors)", worst, VISIBILITY_BOUND),
        Check::at_most("worst |GPU − twin| (bent normal, unit)", worst_bent, BENT_BOUND),
    ]
}
