//! The default configuration's tracer, the anisotropic pyramid at σ = 4
//! read through the texture unit's trilinear filter, against the exact
//! filter (lavapipe, validation on), with a bound derived per value from
//! the filter's precision instead of one number (0.15) for every pixel.
//!
//! The derivation. A sample reads μ = w · textureLod(directional, LOD),
//! w = |direction|: the texture unit blends the RGBA16F levels, 0 up, two
//! mips at a time by the LOD's fraction. It resolves each texel fraction
//! to `subTexelPrecisionBits` and the LOD's to `mipmapPrecisionBits` (as
//! the device reports them: lavapipe 8 and 4, Vulkan's floor 4 and 4), so
//! each moves the value by at most 2^-bits of the range of the texels it
//! blends: 3 axes plus the LOD fraction, plus the f16 result's own
//! rounding (2^-10 of the largest texel). So |μ' − μ| ≤ κ_R·R_s + κ_M·M_s, R_s and M_s the range and the
//! largest value of what the sample reads.
//!
//! Every texel of a pyramid R (M) holds the range (largest) of all a
//! sample reading it can read: its 3³ neighbourhood, the 3³ around its
//! parent and its neighbours' children. The twin's
//! sample is linear in the texels, so the twin tracing μ ± (κ_R·R + κ_M·M)
//! sees at each sample at least (at most) the extinction the texture unit
//! does; steps do not depend on the values, the front-to-back product is
//! monotone in each sample's extinction, and a cone that stops (opacity ≥
//! 0.995) holds at most 0.005: so the hardware's value lies in
//! [V(μ + ·) − 0.005, V(μ − ·) + 0.005] for every cone, sector and AO,
//! widened by the twin's agreement with the GPU (1e-3, tests/occlusion.rs)
//! and the snorm16 store (2/32767).

mod common;

use common::filter_bound::{bounding, kappa_range, STOP, TWIN};
use dirocc::camera::Camera;
use dirocc::env::EnvMap;
use dirocc::hemisphere::{ConeSet, SectorLayout};
use dirocc::occlusion::twin::trace_pixel;
use dirocc::occlusion::{Method, VoxelFilter};
use dirocc::occlusion_core::CoreSettings;
use dirocc::passes::resolve::OutputQuantity;
use dirocc::renderer::{RenderSettings, Renderer};
use dirocc::scene::Scene;
use dirocc::shaders::Shaders;
use dirocc::voxel::VoxelMips;
use glam::Vec3;

#[test]
fn hardware_filter_stays_within_its_derived_bound_of_the_exact_filter() {
    let _l = common::lock();
    let scene = Scene::default_scene();
    // No concentrated source: hemisphere cones only (a light cone's jumps
    // depend on the pyramid, so the largest-read pyramid would not follow
    // its samples).
    let env = EnvMap::constant(64, 32, [1.0; 3]);
    let cam = Camera { eye: Vec3::new(2.8, 2.3, 4.4), target: Vec3::new(0.0, 0.45, 0.2), up: Vec3::Y, fov_y_deg: 45.0 };
    let mut s = RenderSettings::new([160, 90], cam, OutputQuantity::Irradiance);
    s.capture = true;
    // The defaults: multi, the anisotropic pyramid at its density, the
    // hardware filter, trace scale 0.5; 64³ voxels to keep the twin quick.
    let core = CoreSettings { voxels: 64, ..CoreSettings::default() };
    assert_eq!((core.method, core.voxel_mips), (Method::Multi, VoxelMips::Anisotropic));
    assert_eq!(s.frame.voxel_filter, VoxelFilter::Hardware);
    let gpu = common::gpu();
    let mut r = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, core, s).unwrap();
    assert!(r.lights().is_empty());
    r.render_frame(true).unwrap();
    let hw = r.read_capture().unwrap();
    r.settings.frame.voxel_filter = VoxelFilter::Exact;
    r.render_frame(true).unwrap();
    let ex = r.read_capture().unwrap();
    common::assert_no_validation_messages(&gpu);
    common::assert_all_finite(&hw.trace_visibility);
    common::assert_all_finite(&ex.trace_visibility);

    let core = *r.core_settings();
    let trace = r.settings.frame.trace_params(core.voxel_mips);
    assert!(ex.voxel_depth.is_some(), "anisotropic");
    let cones = ConeSet::new(core.cones).unwrap();
    let layout = SectorLayout::new(&cones, core.sectors).unwrap();
    let kappa = kappa_range(&gpu.info);
    println!(
        "device: subTexelPrecisionBits {}, mipmapPrecisionBits {}: κ_R = {kappa:.4}",
        gpu.info.sub_texel_precision_bits, gpu.info.mipmap_precision_bits
    );
    let real = ex.pyramid();
    let (more, less) = bounding(&ex, kappa, &real);
    let slack = STOP + TWIN + 2.0 / 32767.0;
    let (mut pixels, mut worst, mut worst_share, mut bounds, mut tight) = (0, 0.0f64, 0.0f64, Vec::new(), 0);
    for y in 0..ex.trace_size[1] {
        for x in 0..ex.trace_size[0] {
            let Some((world, n)) = ex.trace_point([x, y]) else { continue };
            let hi = trace_pixel(&less, &ex.grid, &cones, &layout, &trace, world, n, &[]);
            let lo = trace_pixel(&more, &ex.grid, &cones, &layout, &trace, world, n, &[]);
            let mut values = vec![(hw.trace_tile(0, [x, y])[0], ex.trace_tile(0, [x, y])[0], lo.ao, hi.ao)];
            for i in 0..core.sectors {
                let i32 = i as u32;
                values.push((hw.trace_sector(i32, [x, y]), ex.trace_sector(i32, [x, y]), lo.sectors[i], hi.sectors[i]));
            }
            for (k, (h, e, lo, hi)) in values.into_iter().enumerate() {
                let (h, e) = (h as f64, e as f64);
                assert!(
                    h >= lo - slack && h <= hi + slack,
                    "trace pixel ({x}, {y}) value {k}: hardware {h} outside [{:.4}, {:.4}] (exact {e})",
                    lo - slack,
                    hi + slack
                );
                // What this allows |hardware − exact| to be here.
                let b = (e - lo + slack).max(hi + slack - e);
                let d = (h - e).abs();
                worst = worst.max(d);
                worst_share = worst_share.max(d / b);
                tight += (b < 0.15) as usize;
                bounds.push(b);
            }
            pixels += 1;
        }
    }
    bounds.sort_by(f64::total_cmp);
    let q = |f: f64| bounds[((bounds.len() - 1) as f64 * f) as usize];
    println!(
        "hardware vs exact filter: {pixels} trace pixels, {} values; worst |Δ| {worst:.3e} ({worst_share:.3} of its bound); \
         bounds: median {:.2e}, 90 % {:.2e}, max {:.2e}; {tight} values bounded below 0.15",
        bounds.len(),
        q(0.5),
        q(0.9),
        q(1.0)
    );
    // Measured 2226 geometry trace pixels; less a tenth.
    assert!(pixels >= 2000, "only {pixels} geometry trace pixels");
    // The bound must stay a check: one that widened to [0, 1] would pass any
    // hardware value. Its width grows with κ_R. Measured (median, 90 %):
    // (0.144, 0.287) at κ_R = 0.0156 (8 bits for both fractions) and
    // (0.459, 0.646) at 0.0742 (lavapipe's 8 and 4; its filter equals the
    // exact one at every value, worst |Δ| 0: llvmpipe blends RGBA16F in
    // float). Bounds: 1.25× the line through both, at this device's κ_R.
    let at = |w8: f64, w4: f64| 1.25 * (w8 + (w4 - w8) * (kappa - 0.0156) / (0.0742 - 0.0156)).max(w8);
    assert!(
        q(0.5) <= at(0.144, 0.459) && q(0.9) <= at(0.287, 0.646),
        "the derived bounds widened: median {}, 90 % {} at κ_R {kappa}",
        q(0.5),
        q(0.9)
    );
}
