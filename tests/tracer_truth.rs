//! The tracer against ray-traced truth at the default settings (issue 27):
//! `decompose` on one tuning case (pillars under city, where the tracer's
//! dark bias is largest) and one validation case (bunny_floor under venice,
//! docs/accuracy/split.md), so that a tracer that gets worse, or returns
//! V ≡ 1 or V ≡ 0, fails here and not only in a sweep someone has to run.
//!
//! The bounds are today's measured values (fixed seeds: the same numbers on
//! every run on one device) with a stated margin: 25 % on an rRMSE, 2
//! points of bias towards dark and up to +3 % towards bright (the goal is
//! |bias| ≤ 3 %, so a tracer that improves passes). V ≡ 1 puts the final
//! bias above +3 % (each case scores the `none` frame, which is V ≡ 1, and
//! checks it: +19.7 % and +12.9 % measured), V ≡ 0 at −100 %.

mod common;

use dirocc::accuracy::decompose::{decompose, DecomposeOptions, Decomposition};
use dirocc::accuracy::metrics::ErrorStats;

/// Where specular occlusion is scored (the sector estimator against the
/// bent-cone baseline, `specular_beats_the_bent_cone`).
const SPECULAR_ROUGHNESS: [f64; 4] = [0.1, 0.25, 0.5, 1.0];

fn case(scene: &str, env: &str) -> Decomposition {
    let gpu = common::gpu();
    let path = format!("{}/assets/scenes/{scene}.glb", env!("CARGO_MANIFEST_DIR"));
    let loaded = dirocc::app::Loaded::still(
        gpu.clone(),
        dirocc::shaders::Shaders::embedded(),
        dirocc::scene::Scene::from_spec(&path).unwrap(),
        scene.into(),
        common::env_asset(env),
    );
    let mut args = dirocc::app::RenderArgs::default();
    (args.width, args.height) = (96, 54);
    args.scene = Some(path);
    // The `none` frame is what a tracer returning V ≡ 1 would give: scored
    // beside, it shows the bias bounds below can tell.
    let opts = DecomposeOptions {
        spp: 64,
        seed: 1,
        cone_rays: 16,
        baselines: vec![dirocc::occlusion::Method::None],
        specular_roughness: SPECULAR_ROUGHNESS.to_vec(),
        specular_spp: 64,
    };
    let d = decompose(&loaded, &args, &opts).unwrap();
    println!("{scene} / {env} specular occlusion:\n{}", d.specular_table());
    for stage in &d.stages {
        common::assert_all_finite(&stage.image);
    }
    common::assert_no_validation_messages(&gpu);
    let [(_, unoccluded)] = d.baselines[..] else { panic!("one baseline") };
    println!("{scene} / {env}: V ≡ 1 (method none) has bias {:+.4}", unoccluded.bias);
    assert!(unoccluded.bias > 0.03, "V ≡ 1 would pass the +3 % bias bound here: {:+.4}", unoccluded.bias);
    d
}

/// Specular occlusion from the traced sectors is closer to the traced lobe
/// visibility than the bent-cone baseline from the same frame's AO and
/// bent normal, at every roughness scored (issue 30).
fn specular_beats_the_bent_cone(d: &Decomposition, case: &str) {
    assert_eq!(d.specular.len(), SPECULAR_ROUGHNESS.len());
    for r in &d.specular {
        let (sectors, cone) = (r.sectors_traced.rrmse, r.bent_cone_traced.rrmse);
        assert!(
            sectors.is_finite() && sectors < cone,
            "{case}, roughness {}: sectors {sectors:.4} rRMSE, no better than the bent cone's {cone:.4}",
            r.roughness
        );
    }
}

fn stage<'a>(d: &'a Decomposition, name: &str) -> &'a ErrorStats {
    &d.stages.iter().find(|s| s.name == name).unwrap_or_else(|| panic!("no stage {name}")).error
}

/// Tuning case: what the tracer adds over exact rays against the voxel
/// occupancy. Measured at `e21cc2b` (lavapipe, level 0 from the face
/// coverage): +2.42 points of rRMSE and −3.00 points of bias; the final
/// frame 14.26 % rRMSE, −7.64 % bias (at `9f65ec8`, before it: +5.84,
/// −6.45, 16.18 %, −10.42 %).
#[test]
fn the_tracer_adds_no_more_than_it_did_on_a_tuning_case() {
    let _lock = common::lock();
    let d = case("pillars", "city");
    specular_beats_the_bent_cone(&d, "pillars / city");
    let (voxels, tracing, last) = (stage(&d, "voxels"), stage(&d, "tracing"), stage(&d, "upsample"));
    let added = tracing.rrmse - voxels.rrmse;
    let dark = tracing.bias - voxels.bias;
    println!("pillars / city: the tracer adds {added:.4} rRMSE, {dark:+.4} bias; final {last:?}");
    assert!(added <= 0.0242 * 1.25, "the tracer adds {added:.4} of rRMSE (was 0.0242)");
    assert!((-0.0300 - 0.02..=0.03).contains(&dark), "the tracer's bias {dark:+.4} (was −0.0300)");
    assert!(last.rrmse <= 0.1426 * 1.25, "final rRMSE {:.4} (was 0.1426)", last.rrmse);
    assert!((-0.0764 - 0.02..=0.03).contains(&last.bias), "final bias {:+.4} (was −0.0764)", last.bias);
}

/// Validation case: the final frame's bias and error. Measured at
/// `e21cc2b` (lavapipe): 10.19 % rRMSE, −5.95 % bias (at `9f65ec8`: 10.43 %,
/// −6.09 %).
#[test]
fn the_bias_on_a_validation_case_is_no_darker_than_it_was() {
    let _lock = common::lock();
    let d = case("bunny_floor", "venice");
    specular_beats_the_bent_cone(&d, "bunny_floor / venice");
    let last = stage(&d, "upsample");
    println!("bunny_floor / venice: final {last:?}");
    assert!(last.rrmse <= 0.1019 * 1.25, "final rRMSE {:.4} (was 0.1019)", last.rrmse);
    assert!((-0.0595 - 0.02..=0.03).contains(&last.bias), "final bias {:+.4} (was −0.0595)", last.bias);
}
