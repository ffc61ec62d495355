//! Shared by the GPU tests: a validated lavapipe context, serialized (two
//! cores; each test owns the device while it runs), and pixel checks.
#![allow(dead_code)]

pub mod directional;
pub mod filter_bound;

use dirocc::gpu::{Context, Gpu, GpuOptions};
use std::sync::{Mutex, MutexGuard};

static GPU_LOCK: Mutex<()> = Mutex::new(());

pub fn lock() -> MutexGuard<'static, ()> {
    GPU_LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// Validation and synchronization validation on: the contract of every GPU test.
pub fn gpu() -> Gpu {
    let _ = env_logger::builder().is_test(true).try_init();
    Context::new(&GpuOptions { device: std::env::var("DIROCC_TEST_DEVICE").ok(), validate: true }).expect(
        "a Vulkan device with the validation layer (apt-get install mesa-vulkan-drivers vulkan-validationlayers)",
    )
}

pub fn assert_no_validation_messages(gpu: &Gpu) {
    let n = gpu.validation_messages();
    assert_eq!(n, 0, "validation messages:\n{}", gpu.validation_log().join("\n---\n"));
}

pub fn assert_all_finite(pixels: &[[f32; 4]]) {
    let bad = pixels.iter().position(|p| p.iter().any(|c| !c.is_finite()));
    assert!(bad.is_none(), "non-finite pixel at index {bad:?}: {:?}", bad.map(|i| pixels[i]));
}

/// Deterministic unit vectors (xorshift), spread over the sphere.
pub fn random_normals(count: usize, seed: u64) -> Vec<glam::DVec3> {
    dirocc::hemisphere::spread_normals(count, seed)
}

pub fn temp_path(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("dirocc-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A committed HDRI, `assets/env/NAME.exr`.
pub fn env_asset(name: &str) -> dirocc::env::EnvMap {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/env").join(format!("{name}.exr"));
    dirocc::env::EnvMap::load_exr(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A scene of meshes, each placed once at a translation, white.
pub fn scene_of(parts: Vec<(dirocc::scene::Mesh, glam::Vec3)>) -> dirocc::scene::Scene {
    let parts = parts.into_iter().map(|(m, at)| (m, glam::Mat4::from_translation(at))).collect();
    dirocc::scene::procedural::scene_of("test", parts)
}

/// Ray-traced ambient occlusion at a surface point: the cosine-weighted
/// share of `spp` directions that reach the sky.
pub fn traced_ao(
    rays: &dirocc::reference::SceneRays,
    p: glam::DVec3,
    n: glam::DVec3,
    spp: u32,
    rng: &mut dirocc::reference::sampling::Pcg32,
) -> f64 {
    use dirocc::reference::sampling::cosine_direction;
    let open = (0..spp).filter(|_| rays.sees_sky(p, n, cosine_direction(n, rng.uniforms::<2>()))).count();
    open as f64 / spp as f64
}

/// Pearson's correlation of two equally long series (NaN if one is constant).
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}
