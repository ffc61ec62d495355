//! Shared by the GPU tests: a validated lavapipe context, serialized (two
//! cores; each test owns the device while it runs), and pixel checks.
#![allow(dead_code)]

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
    let mut s = seed.max(1);
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..count)
        .map(|_| {
            let z = 2.0 * next() - 1.0;
            let phi = 2.0 * std::f64::consts::PI * next();
            let r = (1.0 - z * z).max(0.0).sqrt();
            glam::DVec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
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
    use dirocc::scene::{Instance, Scene};
    let mut scene = Scene { name: "test".into(), meshes: Vec::new(), instances: Vec::new(), view: None };
    for (mesh, at) in parts {
        scene.instances.push(Instance {
            name: mesh.name.clone(),
            mesh: scene.meshes.len(),
            transform: glam::Mat4::from_translation(at),
            base_color: [1.0; 4],
        });
        scene.meshes.push(mesh);
    }
    scene
}
