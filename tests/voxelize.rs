//! The GPU voxelizer against the exact f64 CPU reference on real meshes:
//! never a missed voxel, a bounded overestimate, and mips that match bit
//! for bit. The hard cases (voxel-plane triangles, slivers, thin walls,
//! geometry leaving the grid, tiny and huge scale) are in the hard-case
//! suite, src/hard_cases/voxelizer.rs.

mod common;

use dirocc::passes::voxelize::{VoxelizerChoice, COVERAGE_SCALE};
use dirocc::renderer::voxelizer::voxelize_on_gpu;
use dirocc::scene::Scene;
use dirocc::shaders::Shaders;
use dirocc::voxel::compare::{compare, Comparison};
use dirocc::voxel::coverage::{coverage, unpack};
use dirocc::voxel::twin::{mip_down, voxelize};
use dirocc::voxel::VoxelGrid;

fn check(gpu: &dirocc::gpu::Gpu, name: &str, scene: &Scene, grid: VoxelGrid) -> (Comparison, VoxelizerChoice) {
    let cpu = voxelize(scene, &grid);
    let got = voxelize_on_gpu(gpu, &Shaders::embedded(), scene, grid, VoxelizerChoice::Auto).unwrap();
    // Every level is the exact integer average of the one below.
    for k in 1..got.levels.len() {
        let expect = mip_down(&got.levels[k - 1], grid.resolution >> (k - 1));
        assert!(expect == got.levels[k], "{name}: mip {k} differs from the average of mip {}", k - 1);
    }
    assert!(got.levels[0].iter().all(|v| *v == 0 || *v == 255), "{name}: level 0 is binary");
    check_coverage(name, scene, &grid, &got.coverage);
    let out = compare(&cpu, &got.occupancy());
    println!(
        "{name:<28} R={:<3} exact {:>8}  gpu {:>8}  missed {}  extra {:>6.1}%  >1 voxel {}  >2 {}  skipped {}  ({:?}, voxelize {:.2} ms)",
        grid.resolution,
        out.exact,
        out.gpu,
        out.missed,
        100.0 * out.extra_share(),
        out.beyond_one,
        out.far,
        out.skipped,
        got.voxelizer,
        got.timing.pass_ms("voxelize").unwrap_or(f64::NAN),
    );
    assert_eq!(out.missed, 0, "{name}: GPU missed voxels (x, y, z) {:?}", out.first_missed);
    // The other side (a voxelizer that filled the grid passes the line
    // above): nothing more than two voxels out (src/voxel/compare.rs and
    // the hard-case suite say why), few more than one.
    assert_eq!(out.far, 0, "{name}: GPU voxels more than two voxels from the exact set, e.g. {:?}", out.first_far);
    // Measured 0 on the default scene, the bunny and Suzanne, and at most
    // 0.33 % on the hard-case suite's degenerate triangles: bound 1.5× that
    // worst case, for every mesh.
    let share = out.beyond_one_share();
    assert!(share <= 0.005, "{name}: {} GPU voxels ({:.2}%) lie two voxels out", out.beyond_one, 100.0 * share);
    (out, got.voxelizer)
}

/// The GPU's face coverage against the f64 clip (src/voxel/coverage.rs).
/// The GPU rounds each triangle's share of a voxel to 1/COVERAGE_SCALE
/// (≤ ½/COVERAGE_SCALE of a face per piece), clips in f32 (positions to
/// ~2e-5 of a voxel at 256, ~1e-4 of a face per piece), and may pick the
/// other dominant axis where a normal's largest components tie (45° faces),
/// widening the voxel by Z_MARGIN = 1e-3 along another axis: at most two
/// margins along a chord of √3, 3.5e-3 of a face. Per voxel and axis,
/// |GPU − f64| ≤ pieces · (½/COVERAGE_SCALE + 3.6e-3) + 1e-4.
fn check_coverage(name: &str, scene: &Scene, grid: &VoxelGrid, gpu: &[u32]) {
    let exact = coverage(scene, grid);
    let (mut worst, mut worst_share, mut covered, mut total) = (0.0f64, 0.0f64, 0usize, [0.0f64; 2]);
    let mut facing_differs = 0usize;
    for (i, (&texel, f)) in gpu.iter().zip(&exact.faces).enumerate() {
        let g = unpack(texel);
        let bound = exact.pieces[i] as f64 * (0.5 / COVERAGE_SCALE as f64 + 3.6e-3) + 1e-4;
        for a in 0..3 {
            let d = (g[a] - f[a]).abs();
            assert!(d <= bound, "{name}: voxel {i} axis {a}: GPU coverage {} against {} (bound {bound})", g[a], f[a]);
            worst = worst.max(d);
            worst_share = worst_share.max(d / bound);
            total[0] += g[a];
            total[1] += f[a];
        }
        covered += (exact.pieces[i] > 0) as usize;
        facing_differs += ((texel >> 24) as u8 != exact.facing[i]) as usize;
    }
    println!(
        "{name:<28} coverage: {covered} voxels with pieces, worst |Δ| {worst:.2e} ({worst_share:.2} of its bound), faces {:.1} GPU / {:.1} f64, facing bits differ in {facing_differs}",
        total[0], total[1]
    );
    // Which way the pieces faced (the inside-corner rule reads it): the GPU
    // sets a bit where a piece's share rounds to a unit, the f64 twin where
    // it is half a unit or more, so they part only at that edge: measured
    // in 15, 27 and 27 voxels (≤ 0.08 % of those with pieces); bound 0.1 %.
    assert!(facing_differs * 1000 <= covered, "{name}: facing bits differ in {facing_differs} of {covered} voxels");
    // A voxelizer that wrote nothing would pass the bound where no piece is.
    // Pieces under half a unit round to nothing, so the GPU's total runs
    // low: measured 0.02 % (default scene), 0.17 % (bunny) and 0.33 %
    // (Suzanne); bound 1.5× the largest. Rounding to the nearest unit also
    // rounds pieces up, by under half a unit each; the totals never came
    // out above the f64's (−1e-4 allows the f32 clip's own error).
    let short = (total[1] - total[0]) / total[1];
    assert!(total[1] > 0.0 && (-1e-4..=0.005).contains(&short), "{name}: total coverage {total:?}");
}

fn asset(name: &str) -> Scene {
    Scene::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models").join(name)).unwrap()
}

#[test]
fn real_meshes_have_no_missed_voxels() {
    let _l = common::lock();
    let gpu = common::gpu();
    // The overestimate, per mesh: measured on lavapipe (emulated, the path
    // CI runs) 0.102 % (default scene: axis-aligned boxes and spheres),
    // 4.07 % (bunny) and 3.32 % (Suzanne) more voxels than the exact set;
    // bounds 1.25× those. Hardware conservative rasterization may hand the
    // fragment shader more pixels (the device's extraPrimitiveOverestimation
    // Size), but both paths run the same fragment test (the pixel square
    // against the triangle's edges and box, voxelize.frag), which discards
    // what the rasterizer adds beyond the touched pixels: the same bounds.
    for (name, scene, r, emulated_bound) in [
        ("default scene", Scene::default_scene(), 256, 0.00128),
        ("bunny", asset("bunny.glb"), 128, 0.051),
        ("suzanne", asset("suzanne.glb"), 128, 0.0415),
    ] {
        let grid = VoxelGrid::enclosing(scene.bounds(), r).unwrap();
        let (o, kind) = check(&gpu, name, &scene, grid);
        let bound = emulated_bound;
        assert!(
            o.extra_share() <= bound,
            "{name} ({kind:?}): overestimate {:.2}% of the exact set, bound {:.2}%",
            100.0 * o.extra_share(),
            100.0 * bound
        );
    }
    common::assert_no_validation_messages(&gpu);
}

/// f32 → f16 bits, rounding to nearest even; below f16's normal range to
/// a signed zero (the test rounds its scene the same way).
fn f16_bits(x: f32) -> u16 {
    let b = x.to_bits();
    let sign = ((b >> 16) & 0x8000) as u16;
    if x.abs() < 2f32.powi(-14) {
        return sign;
    }
    let exp = ((b >> 23) & 0xff) as i32 - 127 + 15;
    assert!(exp < 31, "{x} is past f16's range");
    let mant = b & 0x7f_ffff;
    let (keep, rest) = (mant >> 13, mant & 0x1fff);
    let round = rest > 0x1000 || (rest == 0x1000 && keep & 1 == 1);
    let h = ((exp as u32) << 10 | keep) + round as u32;
    sign | h as u16
}

fn f16_value(h: u16) -> f32 {
    let (sign, exp, mant) = (h >> 15, ((h >> 10) & 0x1f) as i32, (h & 0x3ff) as f32);
    let v = if exp == 0 { mant / 1024.0 * 2f32.powi(-14) } else { (1.0 + mant / 1024.0) * 2f32.powi(exp - 15) };
    if sign == 1 {
        -v
    } else {
        v
    }
}

/// A host's compact vertex and index formats (`HostGeometry::position_format`,
/// `index_width`) voxelize as f32 positions and u32 indices do: the default
/// scene with its positions rounded to what f16 holds, or to snorm16 of a
/// power-of-two scale that the draws' transforms carry, voxelized from the
/// host's f16×4 or snorm16×4 vertices and u16 indices gives, bit for bit,
/// the level 0, mips and coverage of the rounded scene uploaded as f32 and
/// u32.
#[test]
fn compact_host_formats_voxelize_as_f32_and_u32_do() {
    use dirocc::gpu::{vk, Buffer};
    use dirocc::occlusion_core::{HostDraw, HostGeometry, IndexWidth, PositionFormat};
    use dirocc::renderer::voxelizer::voxelize_host_on_gpu;
    let _l = common::lock();
    let gpu = common::gpu();
    let shaders = Shaders::embedded();
    let scene = Scene::default_scene();
    const SCALE: f32 = 4.0;
    let extent = scene.meshes.iter().flat_map(|m| m.positions.iter().flatten()).fold(0.0f32, |a, v| a.max(v.abs()));
    assert!(extent <= SCALE, "object coordinates up to {extent}: past the snorm scale {SCALE}");
    let snorm = |v: f32| (v / SCALE * 32767.0).round() as i16;
    let snorm_value = |q: i16| (q as f32 / 32767.0).max(-1.0) * SCALE;
    for format in [PositionFormat::F16x4, PositionFormat::Snorm16x4] {
        // The rounded scene, and its positions as the host stores them.
        let mut rounded = scene.clone();
        let mut words: Vec<u16> = Vec::new();
        for m in &mut rounded.meshes {
            for p in &mut m.positions {
                for c in p.iter_mut() {
                    let (word, value) = match format {
                        PositionFormat::F16x4 => (f16_bits(*c), f16_value(f16_bits(*c))),
                        _ => (snorm(*c) as u16, snorm_value(snorm(*c))),
                    };
                    words.push(word);
                    *c = value;
                }
                words.push(0);
            }
        }
        let grid = VoxelGrid::enclosing(rounded.bounds(), 128).unwrap();
        let want = voxelize_on_gpu(&gpu, &shaders, &rounded, grid, VoxelizerChoice::Auto).unwrap();
        let indices: Vec<u16> =
            scene.meshes.iter().flat_map(|m| m.indices.iter().map(|&i| u16::try_from(i).unwrap())).collect();
        let (mut first_index, mut vertex_offset, mut ranges) = (0u32, 0i32, Vec::new());
        for m in &scene.meshes {
            ranges.push((first_index, m.indices.len() as u32, vertex_offset));
            first_index += m.indices.len() as u32;
            vertex_offset += m.positions.len() as i32;
        }
        // snorm16 decodes to −1..1: the draw's transform scales it back.
        let decode = match format {
            PositionFormat::Snorm16x4 => glam::Mat4::from_scale(glam::Vec3::splat(SCALE)),
            _ => glam::Mat4::IDENTITY,
        };
        let draws = scene
            .instances
            .iter()
            .map(|i| {
                let (first_index, index_count, vertex_offset) = ranges[i.mesh];
                HostDraw {
                    transform: i.transform * decode,
                    first_index,
                    index_count,
                    vertex_offset,
                    bounds: None,
                    buffers: None,
                }
            })
            .collect();
        let vertices = Buffer::with_data(
            &gpu,
            "compact vertices",
            bytemuck::cast_slice(&words),
            vk::BufferUsageFlags::VERTEX_BUFFER,
        )
        .unwrap();
        let index_buffer =
            Buffer::with_data(&gpu, "u16 indices", bytemuck::cast_slice(&indices), vk::BufferUsageFlags::INDEX_BUFFER)
                .unwrap();
        let host = HostGeometry {
            vertices: vertices.raw,
            vertex_bytes: vertices.size,
            vertex_stride: 8,
            position_offset: 0,
            position_format: format,
            indices: index_buffer.raw,
            index_bytes: index_buffer.size,
            index_width: IndexWidth::U16,
            draws,
            bounds: rounded.bounds(),
        };
        let got = voxelize_host_on_gpu(&gpu, &shaders, &host, grid, VoxelizerChoice::Auto).unwrap();
        let occupied = want.levels[0].iter().filter(|v| **v != 0).count();
        println!("{format:?} positions, u16 indices: {occupied} voxels occupied");
        assert!(occupied > 1000, "{format:?}: the scene fills {occupied} voxels");
        for (k, (a, b)) in got.levels.iter().zip(&want.levels).enumerate() {
            let diff = a.iter().zip(b).filter(|(x, y)| x != y).count();
            assert_eq!(diff, 0, "{format:?}: level {k} differs in {diff} voxels");
        }
        // The coverage fields (8 bits each, x y z) and the facing bits.
        let fields = |c: u32| [c & 0xff, (c >> 8) & 0xff, (c >> 16) & 0xff, c >> 24];
        let (mut differing, mut worst) = (0, 0u32);
        for (a, b) in got.coverage.iter().zip(&want.coverage).filter(|(x, y)| x != y) {
            differing += 1;
            let (fa, fb) = (fields(*a), fields(*b));
            assert_eq!(fa[3], fb[3], "{format:?}: a voxel's facing bits differ");
            worst = worst.max((0..3).map(|k| fa[k].abs_diff(fb[k])).max().unwrap());
        }
        println!("{format:?}: coverage differs in {differing} voxels, by at most {worst} unit(s)");
        match format {
            PositionFormat::F16x4 => assert_eq!(differing, 0, "{format:?}: the coverage differs in {differing} voxels"),
            // The device decodes snorm16 to its own rounding of q / 32767
            // (Vulkan leaves it to the implementation within an ulp): a
            // position moves by an ulp, enough to round a clipped area
            // into the next unit. Measured 4 voxels (lavapipe) by 1 unit.
            _ => assert!(differing <= 64 && worst <= 1, "{format:?}: {differing} voxels, by up to {worst}"),
        }
    }
    // A position that does not fit its vertex is refused by name.
    let tiny = HostGeometry {
        vertices: vk::Buffer::null(),
        vertex_bytes: 64,
        vertex_stride: 6,
        position_offset: 0,
        position_format: PositionFormat::F16x4,
        indices: vk::Buffer::null(),
        index_bytes: 0,
        index_width: IndexWidth::U16,
        draws: Vec::new(),
        bounds: scene.bounds(),
    };
    let grid = VoxelGrid::enclosing(scene.bounds(), 32).unwrap();
    let e =
        voxelize_host_on_gpu(&gpu, &shaders, &tiny, grid, VoxelizerChoice::Auto).err().expect("refused").to_string();
    assert!(e.contains("F16x4") && e.contains("6 bytes"), "{e}");
    common::assert_no_validation_messages(&gpu);
}

/// A host's draws with their own vertex and index buffers
/// (`HostDraw::buffers`): the default scene with every mesh in buffers of
/// its own, except the first, which stays in the geometry's, voxelizes as
/// the scene uploaded into one pair, bit for bit (levels and coverage).
#[test]
fn draws_with_their_own_buffers_voxelize_as_one_buffer_does() {
    use dirocc::gpu::{vk, Buffer};
    use dirocc::occlusion_core::{DrawBuffers, HostDraw, HostGeometry, IndexWidth, PositionFormat};
    use dirocc::renderer::voxelizer::voxelize_host_on_gpu;
    let _l = common::lock();
    let gpu = common::gpu();
    let shaders = Shaders::embedded();
    let scene = Scene::default_scene();
    let grid = VoxelGrid::enclosing(scene.bounds(), 128).unwrap();
    let want = voxelize_on_gpu(&gpu, &shaders, &scene, grid, VoxelizerChoice::Auto).unwrap();
    let upload = |name: &str, bytes: &[u8], usage| Buffer::with_data(&gpu, name, bytes, usage).unwrap();
    // Per mesh: position and normal per vertex, and its indices from 0.
    let pairs: Vec<(Buffer, Buffer)> = scene
        .meshes
        .iter()
        .map(|m| {
            let v: Vec<f32> = m.positions.iter().zip(&m.normals).flat_map(|(p, n)| [*p, *n]).flatten().collect();
            (
                upload(&format!("{} vertices", m.name), bytemuck::cast_slice(&v), vk::BufferUsageFlags::VERTEX_BUFFER),
                upload(
                    &format!("{} indices", m.name),
                    bytemuck::cast_slice(&m.indices),
                    vk::BufferUsageFlags::INDEX_BUFFER,
                ),
            )
        })
        .collect();
    let draws = scene
        .instances
        .iter()
        .map(|i| {
            let (v, ix) = &pairs[i.mesh];
            let own = DrawBuffers { vertices: v.raw, vertex_bytes: v.size, indices: ix.raw, index_bytes: ix.size };
            HostDraw {
                transform: i.transform,
                first_index: 0,
                index_count: scene.meshes[i.mesh].indices.len() as u32,
                vertex_offset: 0,
                bounds: None,
                buffers: (i.mesh != 0).then_some(own),
            }
        })
        .collect();
    let (v0, i0) = &pairs[0];
    let host = HostGeometry {
        vertices: v0.raw,
        vertex_bytes: v0.size,
        vertex_stride: 24,
        position_offset: 0,
        position_format: PositionFormat::F32x3,
        indices: i0.raw,
        index_bytes: i0.size,
        index_width: IndexWidth::U32,
        draws,
        bounds: scene.bounds(),
    };
    assert!(scene.meshes.len() > 2 && scene.instances.iter().any(|i| i.mesh == 0), "meshes in both kinds of buffers");
    let got = voxelize_host_on_gpu(&gpu, &shaders, &host, grid, VoxelizerChoice::Auto).unwrap();
    for (k, (a, b)) in got.levels.iter().zip(&want.levels).enumerate() {
        let diff = a.iter().zip(b).filter(|(x, y)| x != y).count();
        assert_eq!(diff, 0, "level {k} differs in {diff} voxels");
    }
    assert!(got.coverage == want.coverage, "the coverage differs");
    // A draw past its own index buffer is refused by name.
    let mut bad = host.clone();
    bad.draws[1].index_count += 3;
    let e = voxelize_host_on_gpu(&gpu, &shaders, &bad, grid, VoxelizerChoice::Auto).err().expect("refused").to_string();
    assert!(e.contains("draw 1"), "{e}");
    common::assert_no_validation_messages(&gpu);
}
