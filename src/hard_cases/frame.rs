//! The tangent frame near its singularity, n = −Y (design.md §3): the GLSL
//! frame (`frame.glsl`, through `FrameProbe`) at normals 1e-7 to 1e-3 rad
//! from −Y, on rings of azimuths. Orthonormal and right-handed, the same
//! frame as the f64 one, and continuous: no jump where a fallback could
//! take over, only the turning the singularity forces.

use super::{Case, Check, Ctx};
use crate::error::Result;
use crate::hemisphere::tangent_frame;
use crate::passes::probe::FrameProbe;
use glam::DVec3;

const AREA: &str = "tangent frame";
/// Angles from −Y (rad), four per decade, and azimuths per ring.
const RINGS: std::ops::RangeInclusive<i32> = -28..=-12;
const AZIMUTHS: usize = 64;

pub fn cases() -> Vec<Case> {
    vec![
        Case::new(AREA, "near −Y: orthonormal, right-handed", |c| Ok(probed(c)?.orthonormal.clone())),
        Case::new(AREA, "near −Y: GLSL vs f64", |c| Ok(probed(c)?.against_f64.clone())),
        Case::new(AREA, "near −Y: continuous", |c| Ok(probed(c)?.continuity.clone())),
    ]
}

/// One probe of the rings for the three cases.
fn probed(ctx: &Ctx) -> Result<std::rc::Rc<Near>> {
    ctx.shared("frame near -Y", || near_minus_y(ctx))
}

struct Near {
    orthonormal: Vec<Check>,
    against_f64: Vec<Check>,
    continuity: Vec<Check>,
}

fn d(v: [f32; 3]) -> DVec3 {
    DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

/// The ring of `AZIMUTHS` normals at angle `psi` from −Y, as f32.
fn ring(psi: f64) -> Vec<[f32; 3]> {
    (0..AZIMUTHS)
        .map(|k| {
            let phi = std::f64::consts::TAU * (k as f64 + 0.25) / AZIMUTHS as f64;
            DVec3::new(psi.sin() * phi.cos(), -psi.cos(), psi.sin() * phi.sin()).as_vec3().to_array()
        })
        .collect()
}

fn near_minus_y(ctx: &Ctx) -> Result<Near> {
    let psis: Vec<f64> = RINGS.map(|e| 10f64.powf(e as f64 / 4.0)).collect();
    let normals: Vec<[f32; 3]> = psis.iter().flat_map(|&p| ring(p)).collect();
    let frames = FrameProbe::new(&ctx.gpu, &ctx.shaders)?.frames(&ctx.gpu, &normals)?;
    let finite = Check::finite("t, b values", frames.iter().flat_map(|(t, b)| t.iter().chain(b)));
    let (mut ortho, mut vs_f64) = (0.0f64, 0.0f64);
    for (n, (t, b)) in normals.iter().zip(&frames) {
        let (n, t, b) = (d(*n), d(*t), d(*b));
        let errors = [t.dot(b), t.dot(n), b.dot(n), t.length() - 1.0, b.length() - 1.0, (t.cross(b) - n).length()];
        ortho = errors.iter().fold(ortho, |m, e| m.max(e.abs()));
        let f = tangent_frame(n);
        vs_f64 = vs_f64.max((t - f.t).length()).max((b - f.b).length());
    }
    // Continuity: between neighbours on a ring and between rings, the frame
    // may turn only as the singularity forces. Near −Y the frame is a
    // half-turn about a horizontal axis; walking a ring by Δφ turns that
    // axis by Δφ and t, b by 2Δφ, while n moves by ψΔφ: |Δt|/|Δn| → 2/ψ.
    // Scaled by ψ, the ratio is below 2 (measured 2.00) anywhere a frame is
    // continuous; a fallback frame switching in would jump by O(1) across
    // |Δn| ~ 1e-7.
    let at = |r: usize, k: usize| r * AZIMUTHS + k % AZIMUTHS;
    let mut worst = 0.0f64;
    let mut pair = |i: usize, j: usize, psi: f64| {
        let dn = (d(normals[i]) - d(normals[j])).length();
        let df = (d(frames[i].0) - d(frames[j].0)).length().max((d(frames[i].1) - d(frames[j].1)).length());
        worst = worst.max(psi * df / dn);
    };
    for r in 0..psis.len() {
        for k in 0..AZIMUTHS {
            pair(at(r, k), at(r, k + 1), psis[r]);
            if r + 1 < psis.len() {
                pair(at(r, k), at(r + 1, k), psis[r]);
            }
        }
    }
    Ok(Near {
        // Measured 3.3e-7 (f32 rounding of unit vectors): × 4.5.
        orthonormal: vec![finite.clone(), Check::at_most("worst orthonormality error", ortho, 1.5e-6)],
        // Measured 2.6e-7: × 5.8.
        against_f64: vec![finite.clone(), Check::at_most("worst |GLSL − f64| of t, b", vs_f64, 1.5e-6)],
        continuity: vec![
            finite,
            // The analytic limit 2, +1 % for the chord against the arc and f32.
            Check::at_most("worst ψ·|Δframe|/|Δn| between neighbours", worst, 2.02),
            // The other side: a constant frame would also be "continuous" (and
            // orthonormal to 1e-3 here); the minimal rotation turns by 2Δφ.
            // Measured 2.00, the analytic 2: 1.9 is 5 % under it, five times
            // the 1 % the upper bound gives the chord and f32, while a frame
            // that does not turn reads ≤ 1 (it moves only with n).
            Check::at_least("same ratio, must show the forced turn", worst, 1.9),
        ],
    })
}
