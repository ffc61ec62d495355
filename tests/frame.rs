//! The tangent frame: the GLSL function against the Rust one, on normals the
//! test does not choose plus the six axes and the −Y neighbourhood.

mod common;

use dirocc::hemisphere::tangent_frame;
use dirocc::passes::probe::FrameProbe;
use dirocc::shaders::Shaders;
use glam::DVec3;

#[test]
fn glsl_frame_matches_rust_frame() {
    let _l = common::lock();
    let gpu = common::gpu();
    let mut normals: Vec<[f32; 3]> =
        common::random_normals(10_000, 0xf4a3e).into_iter().map(|n| [n.x as f32, n.y as f32, n.z as f32]).collect();
    for axis in [DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z] {
        normals.push(axis.as_vec3().to_array());
    }
    // The singular neighbourhood: s² = n_x² + n_z² from 1e-1 down to 1e-18,
    // then well inside the fixed fallback (s² = 1e-24; FRAME_EPS is 1e-20,
    // and no point sits near it, where f32 and f64 rounding could disagree).
    for e in (1..=18).chain([24]) {
        let s = 10f32.powf(-(e as f32) / 2.0);
        for (x, z) in [(s, 0.0), (0.0, s), (-s, s), (s * 0.3, -s)] {
            let n = glam::Vec3::new(x, -1.0, z).normalize();
            normals.push(n.to_array());
        }
    }
    let frames = FrameProbe::new(&gpu, &Shaders::embedded()).unwrap().frames(&gpu, &normals).unwrap();
    let mut worst = 0.0f64;
    for (n, (t, b)) in normals.iter().zip(&frames) {
        // The reference sees the same f32 normal the shader saw.
        let f = tangent_frame(DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64));
        let dt = (DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64) - f.t).length();
        let db = (DVec3::new(b[0] as f64, b[1] as f64, b[2] as f64) - f.b).length();
        assert!(t.iter().chain(b).all(|c| c.is_finite()), "non-finite frame at {n:?}");
        worst = worst.max(dt).max(db);
        // Measured ≤ 3.2e-7 (f32 rounding of unit vectors): 5×.
        assert!(dt < 1.6e-6 && db < 1.6e-6, "n = {n:?}: GPU t {t:?} b {b:?}, CPU {f:?}");
    }
    println!("tangent frame, GLSL vs Rust over {} normals: worst |Δ| {worst:.2e}", normals.len());
    common::assert_no_validation_messages(&gpu);
}
