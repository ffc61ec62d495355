//! Scenes that move (lavapipe, validation and synchronization validation
//! on): after instances move, every level of the voxel pyramid equals a
//! fresh voxelization of the scene as it now stands, bit for bit, under each
//! re-voxelization strategy — across frames that move, rotate, take an
//! object out of the grid and half back in, move nothing, and move an
//! instance for the first time (the anisotropic pyramid also against the
//! f64 construction of each frame's occupancy); and a moving occluder's occlusion moves
//! with it, held to the CPU twin of the tracer.

mod common;
use common::directional::Base;

use dirocc::camera::Camera;
use dirocc::env::EnvMap;
use dirocc::hemisphere::{ConeSet, SectorLayout};
use dirocc::occlusion::twin::trace_pixel;
use dirocc::occlusion::{Method, VoxelFilter};
use dirocc::occlusion_core::{CoreSettings, MapSize, Revoxelize};
use dirocc::passes::resolve::OutputQuantity;
use dirocc::renderer::{RenderSettings, Renderer, TraceCapture};
use dirocc::scene::motion::posed;
use dirocc::scene::procedural::{box_mesh, quad_grid, Facing};
use dirocc::scene::{Aabb, Scene};
use dirocc::shaders::Shaders;
use dirocc::voxel::VoxelMips;
use glam::{Mat4, Quat, Vec2, Vec3};

const SIZE: [u32; 2] = [24, 16];

fn settings(grid_bounds: Aabb, revoxelize: Revoxelize, mips: VoxelMips, voxels: u32) -> (CoreSettings, RenderSettings) {
    let cam = Camera { eye: Vec3::new(2.8, 2.3, 4.4), target: Vec3::new(0.0, 0.45, 0.2), up: Vec3::Y, fov_y_deg: 45.0 };
    let mut s = RenderSettings::new(SIZE, cam, OutputQuantity::Irradiance);
    s.capture = true;
    let core = CoreSettings {
        method: Method::Ao,
        voxels,
        voxel_mips: mips,
        revoxelize,
        voxel_bounds: Some(grid_bounds),
        ..CoreSettings::default()
    };
    (core, s)
}

/// Every level of the pyramid: the voxel image's levels and, anisotropic,
/// the directional levels as f32 bits.
fn pyramid_bits(c: &TraceCapture) -> (Vec<Vec<u8>>, Vec<Vec<[u32; 3]>>) {
    let directional = c.directional_levels.iter().map(|l| l.iter().map(|v| v.map(f32::to_bits)).collect()).collect();
    (c.voxel_levels.clone(), directional)
}

fn fresh_pyramid(
    scene: &Scene,
    env: &EnvMap,
    (c, s): (CoreSettings, RenderSettings),
) -> (Vec<Vec<u8>>, Vec<Vec<[u32; 3]>>) {
    let gpu = common::gpu();
    let mut r = Renderer::new(&gpu, &Shaders::embedded(), scene, env, c, s).expect("renderer");
    r.render_frame(true).expect("frame");
    let bits = pyramid_bits(&r.read_capture().unwrap());
    common::assert_no_validation_messages(&gpu);
    bits
}

/// Where the default scene's instances are in each frame: moves and turns,
/// the cup out of the grid and then straddling its edge, a frame where
/// nothing moves, and the box stack moving for the first time.
fn poses(scene: &Scene, grid_max_x: f32) -> Vec<Vec<Mat4>> {
    let find = |name: &str| scene.instances.iter().position(|i| i.name == name).unwrap();
    let (cup, stack, sphere) = (find("cup"), find("box_stack"), find("sphere"));
    let loaded: Vec<Mat4> = scene.instances.iter().map(|i| i.transform).collect();
    let mut frames = vec![loaded.clone()];
    let mut next = |f: &dyn Fn(&mut Vec<Mat4>)| {
        let mut p = frames.last().unwrap().clone();
        f(&mut p);
        frames.push(p);
    };
    next(&|p| {
        p[sphere] = Mat4::from_translation(Vec3::new(0.47, 0.5, 0.9));
        p[cup] = Mat4::from_rotation_translation(Quat::from_rotation_y(0.5), Vec3::new(-1.3, 0.0, 0.6));
    });
    next(&|p| p[sphere] = Mat4::from_translation(Vec3::new(-1.1, 0.5, -0.2)));
    next(&|p| p[cup] = Mat4::from_translation(Vec3::new(50.0, 0.0, 0.0)));
    next(&|p| p[cup] = Mat4::from_translation(Vec3::new(grid_max_x - 0.3, 0.0, 0.6)));
    next(&|_| {});
    next(&|p| p[stack] = Mat4::from_rotation_translation(Quat::from_rotation_y(-0.3), Vec3::new(1.1, 0.05, 0.4)));
    frames
}

#[test]
fn every_strategy_leaves_the_pyramid_equal_to_a_fresh_voxelization() {
    let _l = common::lock();
    let scene = Scene::default_scene();
    let env = EnvMap::constant(32, 16, [1.0; 3]);
    let bounds = scene.bounds();
    let voxels = 128;
    let grid = dirocc::voxel::VoxelGrid::enclosing(bounds, voxels).unwrap();
    let grid_max_x = grid.origin[0] + grid.voxel_size * voxels as f32;
    let frames = poses(&scene, grid_max_x);
    let configs = [
        (Revoxelize::Full, VoxelMips::Isotropic),
        (Revoxelize::Layered, VoxelMips::Isotropic),
        (Revoxelize::Region, VoxelMips::Isotropic),
        (Revoxelize::Region, VoxelMips::Anisotropic),
    ];
    for mips in [VoxelMips::Isotropic, VoxelMips::Anisotropic] {
        let fresh: Vec<_> = frames
            .iter()
            .map(|p| fresh_pyramid(&posed(&scene, p), &env, settings(bounds, Revoxelize::Full, mips, voxels)))
            .collect();
        // The poses change the voxels (else equality would prove nothing).
        for w in fresh.windows(2).take(4) {
            assert_ne!(w[0].0[0], w[1].0[0], "consecutive poses give the same level 0");
        }
        for (strategy, _) in configs.iter().filter(|(_, m)| *m == mips) {
            let gpu = common::gpu();
            let (c, s) = settings(bounds, *strategy, mips, voxels);
            let mut r = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, c, s).expect("renderer");
            for (i, pose) in frames.iter().enumerate() {
                r.set_instance_transforms(pose).unwrap();
                r.render_frame(true).unwrap();
                let capture = r.read_capture().unwrap();
                let got = pyramid_bits(&capture);
                if mips == VoxelMips::Anisotropic {
                    // Not only equal to a fresh GPU build (which shares any
                    // error of the mips pass): every stored level above 0 is
                    // the f64 construction of this frame's level 0, step by
                    // step and as a chain, after each region update.
                    let name = format!("{strategy:?}/{mips:?} frame {i}");
                    let (level0, above) = capture.directional_levels.split_first().expect("level 0");
                    common::directional::check_levels_f64(&name, Base::Stored(level0), voxels, above);
                }
                let want = &fresh[i];
                for (k, (a, b)) in got.0.iter().zip(&want.0).enumerate() {
                    let diff = a.iter().zip(b).filter(|(x, y)| x != y).count();
                    assert_eq!(diff, 0, "{strategy:?}/{mips:?} frame {i}: level {k} differs in {diff} voxels");
                }
                assert_eq!(got.0.len(), want.0.len());
                for (k, (a, b)) in got.1.iter().zip(&want.1).enumerate() {
                    let diff = a.iter().zip(b).filter(|(x, y)| x != y).count();
                    assert_eq!(
                        diff,
                        0,
                        "{strategy:?}/{mips:?} frame {i}: directional level {} differs in {diff}",
                        k + 1
                    );
                }
                assert_eq!(got.1.len(), want.1.len());
            }
            // What each frame ran: frame 5 moved nothing, so no voxel pass ran.
            let t = &r.timings;
            let ran = |f: usize, pass: &str| t[f].passes.iter().any(|p| p.name == pass);
            assert!(!ran(5, "voxelize") && !ran(5, "voxel_mips") && !ran(5, "instances_update"), "{strategy:?}");
            assert!(t[5].culled.iter().any(|c| c.name == "voxelize" && c.reason.contains("nothing moved")));
            assert!(ran(1, "instances_update") && ran(1, "voxel_mips"), "{strategy:?}");
            match strategy {
                Revoxelize::Layered => {
                    // The static voxels are made when an instance first moves
                    // (frame 0 voxelizes as `full` does) and rebuilt only when
                    // another moves for the first time.
                    let rebuilt: Vec<usize> = (0..t.len()).filter(|&f| ran(f, "voxelize_static")).collect();
                    assert_eq!(rebuilt, vec![1, 6], "frames that rebuilt the static voxels");
                }
                Revoxelize::Region => {
                    assert!(ran(1, "voxel_clear") && !ran(1, "voxelize_static"));
                }
                Revoxelize::Full => {}
            }
            common::assert_no_validation_messages(&gpu);
        }
    }
}

/// A floor and a box hovering over it: a floor pixel under the box is
/// occluded, open once the box moves away, and occluded again when it
/// returns — each frame's AO held to the CPU twin traced through that
/// frame's voxels.
#[test]
fn a_moving_occluder_moves_its_occlusion() {
    let _l = common::lock();
    let floor = quad_grid("floor", Vec2::splat(4.0), [8, 8]);
    let block = box_mesh("block", Vec3::ZERO, Vec3::new(0.5, 0.1, 0.5), Facing::Outward);
    let over = Mat4::from_translation(Vec3::new(0.0, 0.5, 0.0));
    let away = Mat4::from_translation(Vec3::new(1.4, 0.5, -1.4));
    let scene = dirocc::scene::procedural::scene_of("occluder", vec![(floor, Mat4::IDENTITY), (block, over)]);
    let mut bounds = scene.bounds();
    bounds = bounds.union(&Aabb { min: Vec3::new(-2.0, 0.0, -2.0), max: Vec3::new(2.0, 1.0, 2.0) });
    let env = EnvMap::constant(32, 16, [1.0; 3]);
    // Low enough to see the floor under the box, through the gap below it.
    let cam = Camera { eye: Vec3::new(2.5, 0.9, 0.3), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 50.0 };
    let size = [48, 48];
    let mut s = RenderSettings::new(size, cam, OutputQuantity::Irradiance);
    s.frame.trace_scale = 1.0;
    s.frame.voxel_filter = VoxelFilter::Exact;
    s.capture = true;
    let core = CoreSettings { method: Method::Ao, voxels: 64, voxel_bounds: Some(bounds), ..CoreSettings::default() };
    let trace = s.frame.trace_params(core.voxel_mips);
    let gpu = common::gpu();
    let mut r = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, core, s).expect("renderer");
    let cones = ConeSet::new(core.cones).unwrap();
    let layout = SectorLayout::new(&cones, 1).unwrap();
    // The floor pixel nearest the point below the box's centre.
    let mut ao = Vec::new();
    for block_at in [over, away, over] {
        r.set_instance_transforms(&[Mat4::IDENTITY, block_at]).unwrap();
        r.render_frame(true).unwrap();
        let c = r.read_capture().unwrap();
        common::assert_all_finite(&c.visibility);
        // The floor pixel nearest a point under the box, 0.3 m in from its edge.
        let target = glam::DVec3::new(0.2, 0.0, 0.0);
        let (p, world, n) = (0..size[1])
            .flat_map(|y| (0..size[0]).map(move |x| [x, y]))
            .filter_map(|p| c.trace_point(p).map(|(w, n)| (p, w, n)))
            .filter(|(_, w, _)| w.y.abs() < 1e-3)
            .min_by(|a, b| a.1.distance(target).total_cmp(&b.1.distance(target)))
            .expect("a floor pixel");
        // A pixel here spans 2.6 m · 2 tan 25° / 48 ≈ 5 cm of floor, so the
        // nearest lies within half its diagonal (measured 1.6 cm): one pixel.
        assert!(world.distance(target) < 0.05, "nearest floor point {world}");
        let cpu = trace_pixel(&c.pyramid(), &c.grid, &cones, &layout, &trace, world, n, &[]);
        let gpu_ao = c.tile(size, 0, p)[0] as f64;
        // Measured ≤ 7.0e-6 (f32 against f64; tests/occlusion.rs sees up to
        // 1.7e-5 on the default scene): 1e-4 leaves another driver's order.
        assert!((gpu_ao - cpu.ao).abs() <= 1e-4, "pixel {p:?}: AO {gpu_ao} vs CPU twin {}", cpu.ao);
        ao.push(gpu_ao);
    }
    println!("AO under the box, after it moved away, after it came back: {ao:?}");
    // Measured 0.416 under the box and 0.968 with it away (2026-12-17,
    // lavapipe; the open floor's grazing cones still meet the floor's own
    // voxels): the bounds sit 0.18 above the occluded value and 0.04 below
    // the open one, of the 0.55 between them, with room for another driver.
    assert!(ao[0] < 0.6, "under the box the floor is occluded: {ao:?}");
    assert!(ao[1] > 0.93, "with the box away the floor is open: {ao:?}");
    assert_eq!(ao[0], ao[2], "the box came back to the same place");
    common::assert_no_validation_messages(&gpu);
}

/// Each kind of change runs the passes it calls for and lists the others
/// with their reason, frame by frame: a camera move runs no voxelization
/// and no prefilter; an environment change prefilters (and cuts lights)
/// without voxelizing; a moved object re-voxelizes its region only.
#[test]
fn each_change_runs_only_the_work_it_calls_for() {
    let _l = common::lock();
    let scene = Scene::default_scene();
    let (mut c, mut s) = settings(scene.bounds(), Revoxelize::Region, VoxelMips::Isotropic, 64);
    (c.method, c.sectors, c.sector_map) = (Method::Multi, 3, MapSize([16, 8]));
    s.capture = false;
    let gpu = common::gpu();
    let mut r = Renderer::new(&gpu, &Shaders::embedded(), &scene, &common::env_asset("sky"), c, s).expect("renderer");
    let mut pose: Vec<Mat4> = scene.instances.iter().map(|i| i.transform).collect();
    r.render_frame(false).unwrap();
    r.settings.camera.eye += Vec3::new(0.4, -0.2, 0.3);
    r.render_frame(false).unwrap();
    r.set_env(&common::env_asset("studio")).unwrap();
    r.render_frame(false).unwrap();
    let sphere = scene.instances.iter().position(|i| i.name == "sphere").unwrap();
    pose[sphere] = Mat4::from_translation(Vec3::new(0.3, 0.5, 0.7));
    r.set_instance_transforms(&pose).unwrap();
    r.render_frame(true).unwrap();
    let images = r.read_images().unwrap();
    common::assert_all_finite(&images.hdr);
    let t = &r.timings;
    assert_eq!(t.len(), 4);
    let ran = |f: usize, pass: &str| t[f].passes.iter().any(|p| p.name == pass);
    let why = |f: usize, pass: &str| t[f].culled.iter().find(|c| c.name == pass).map(|c| c.reason.clone());
    let voxel_work = ["instances_update", "voxel_clear", "voxelize", "voxel_mips"];
    // Multi reads the sector maps (the classic map is culled: nothing reads it).
    let env_work = ["env_sectors", "light_extract"];
    for p in ["voxelize", "voxel_mips", "env_sectors"] {
        assert!(ran(0, p), "frame 0 runs {p}");
    }
    // The camera moved.
    for p in voxel_work.iter().chain(&env_work) {
        assert!(!ran(1, p), "a camera move ran {p}");
    }
    assert!(why(1, "voxelize").is_some_and(|w| w.contains("scene static")), "{:?}", t[1].culled);
    assert!(why(1, "env_sectors").is_some_and(|w| w.contains("unchanged")), "{:?}", t[1].culled);
    // What the light cones read of the empty space follows the pyramid: made
    // in frame 0 and after the move (frame 3) only.
    for p in ["occupied_box", "empty_distance"] {
        assert!(ran(0, p) && ran(3, p), "frames 0 and 3 run {p}");
        for f in [1, 2] {
            assert!(!ran(f, p), "frame {f} ran {p}");
            assert!(why(f, p).is_some_and(|w| w.contains("pyramid unchanged")), "{:?}", t[f].culled);
        }
    }
    // The environment changed (studio holds lights, which are cut out).
    assert!(!r.lights().is_empty());
    for p in env_work {
        assert!(ran(2, p), "an environment change runs {p}");
    }
    for p in voxel_work {
        assert!(!ran(2, p), "an environment change ran {p}");
    }
    // An object moved: its region only (a clear of boxes, not of the grid).
    for p in voxel_work {
        assert!(ran(3, p), "a move runs {p}");
    }
    for p in env_work {
        assert!(!ran(3, p), "a move ran {p}");
    }
    let boxes = |f: usize| {
        let clear = t[f].passes.iter().find(|p| p.name == "voxel_clear").unwrap();
        clear.scopes.iter().map(|s| s.name.clone()).collect::<Vec<_>>()
    };
    assert!(boxes(0).is_empty(), "frame 0 clears the whole grid: {:?}", boxes(0));
    let moved = boxes(3);
    assert!(!moved.is_empty() && moved.iter().all(|b| b.starts_with("box ")), "{moved:?}");
    println!("frame 3 cleared {moved:?}");
    common::assert_no_validation_messages(&gpu);
}

/// A renderer made for another method takes over the voxels of the old
/// one (and its scene pose): its first frame voxelizes nothing, holds the
/// same pyramid, and later moves still update it exactly. A renderer on
/// another grid does not.
#[test]
fn a_new_renderer_adopts_voxels_built_the_same_way() {
    let _l = common::lock();
    let scene = Scene::default_scene();
    let env = EnvMap::constant(32, 16, [1.0; 3]);
    let bounds = scene.bounds();
    let (c, s) = settings(bounds, Revoxelize::Layered, VoxelMips::Isotropic, 64);
    let gpu = common::gpu();
    let grid = dirocc::voxel::VoxelGrid::enclosing(bounds, 64).unwrap();
    let frames = poses(&scene, grid.origin[0] + grid.voxel_size * 64.0);
    let mut old = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, c, s.clone()).expect("renderer");
    for pose in &frames[..3] {
        old.set_instance_transforms(pose).unwrap();
        old.render_frame(true).unwrap();
    }
    let before = pyramid_bits(&old.read_capture().unwrap());

    let other_grid = CoreSettings { voxels: 128, ..c };
    let mut refused = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, other_grid, s.clone()).expect("renderer");
    assert!(!refused.adopt_voxels(&mut old).unwrap(), "voxels of another resolution were taken");
    drop(refused);

    let bent = CoreSettings { method: Method::BentNormal, ..c };
    let mut new = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, bent, s).expect("renderer");
    assert!(new.adopt_voxels(&mut old).unwrap());
    drop(old);
    // The pose carried over: setting it again changes nothing.
    new.set_instance_transforms(&frames[2]).unwrap();
    new.render_frame(true).unwrap();
    assert_eq!(pyramid_bits(&new.read_capture().unwrap()), before);
    let t = &new.timings[0];
    for p in ["voxelize", "voxel_mips", "instances_update", "voxelize_static"] {
        assert!(!t.passes.iter().any(|x| x.name == p), "the adopting renderer ran {p}");
    }
    for (i, pose) in frames.iter().enumerate().skip(3) {
        new.set_instance_transforms(pose).unwrap();
        new.render_frame(true).unwrap();
        let got = pyramid_bits(&new.read_capture().unwrap());
        let want =
            fresh_pyramid(&posed(&scene, pose), &env, settings(bounds, Revoxelize::Full, VoxelMips::Isotropic, 64));
        assert!(got == want, "frame {i} after adopting differs from a fresh voxelization");
    }
    common::assert_no_validation_messages(&gpu);
}

/// A host's own buffers (`Geometry::Host`) with per-draw bounds
/// (`HostDraw::bounds`) under the region strategy: a move, the cup's
/// vertices rewritten in place (squashed, inside its bounds) and
/// `mark_dirty`, the sphere removed, then a second squashed cup added
/// (twice the instance table's size, so the table grows): each leaves every
/// level of the pyramid equal to a fresh voxelization of the scene as it
/// then stands, bit for bit, voxelized in boxes only.
#[test]
fn a_host_s_moves_and_deformations_leave_the_pyramid_equal_to_a_fresh_voxelization() {
    use dirocc::gpu::{vk, Buffer};
    use dirocc::occlusion_core::{Geometry, HostDraw, HostGeometry};
    let _l = common::lock();
    let scene = Scene::default_scene();
    let env = EnvMap::constant(32, 16, [1.0; 3]);
    let voxels = 128;
    let find = |name: &str| scene.instances.iter().position(|i| i.name == name).unwrap();
    let (sphere, cup) = (find("sphere"), find("cup"));
    let cup_mesh = scene.instances[cup].mesh;
    assert_eq!(scene.instances.iter().filter(|i| i.mesh == cup_mesh).count(), 1, "the cup's mesh is its own");
    assert!(scene.meshes.iter().all(|m| !m.indices.is_empty()), "one draw per instance");
    let mut squashed = scene.clone();
    for p in &mut squashed.meshes[cup_mesh].positions {
        p[1] *= 0.6;
    }
    // The scene upload's layout: position and normal per vertex, meshes in order.
    let flat = |s: &Scene| -> Vec<f32> {
        s.meshes.iter().flat_map(|m| m.positions.iter().zip(&m.normals).flat_map(|(p, n)| [*p, *n]).flatten()).collect()
    };
    let indices: Vec<u32> = scene.meshes.iter().flat_map(|m| m.indices.clone()).collect();
    let (mut first_index, mut vertex_offset, mut ranges) = (0u32, 0i32, Vec::new());
    for m in &scene.meshes {
        let bounds = Aabb::from_points(m.positions.iter().map(|p| Vec3::from(*p)));
        ranges.push((first_index, m.indices.len() as u32, vertex_offset, bounds));
        first_index += m.indices.len() as u32;
        vertex_offset += m.positions.len() as i32;
    }
    let draws = scene
        .instances
        .iter()
        .map(|i| {
            let (first_index, index_count, vertex_offset, bounds) = ranges[i.mesh];
            HostDraw {
                transform: i.transform,
                first_index,
                index_count,
                vertex_offset,
                bounds: Some(bounds),
                buffers: None,
            }
        })
        .collect();
    let gpu = common::gpu();
    let vertex_data = flat(&scene);
    let mut vertices = Buffer::with_data(
        &gpu,
        "test host vertices",
        bytemuck::cast_slice(&vertex_data),
        vk::BufferUsageFlags::VERTEX_BUFFER,
    )
    .unwrap();
    let index_buffer = Buffer::with_data(
        &gpu,
        "test host indices",
        bytemuck::cast_slice(&indices),
        vk::BufferUsageFlags::INDEX_BUFFER,
    )
    .unwrap();
    let host = HostGeometry {
        vertices: vertices.raw,
        vertex_bytes: vertices.size,
        vertex_stride: 24,
        position_offset: 0,
        position_format: Default::default(),
        indices: index_buffer.raw,
        index_width: Default::default(),
        index_bytes: index_buffer.size,
        draws,
        bounds: scene.bounds(),
    };
    let (c, s) = settings(scene.bounds(), Revoxelize::Region, VoxelMips::Isotropic, voxels);
    let mut moved: Vec<Mat4> = scene.instances.iter().map(|i| i.transform).collect();
    moved[sphere] = Mat4::from_translation(Vec3::new(0.47, 0.5, 0.9));
    let now = posed(&squashed, &moved);
    let mut removed = now.clone();
    removed.instances.remove(sphere);
    let second_cup = Mat4::from_translation(Vec3::new(-0.9, 0.0, 1.0));
    let mut added = removed.clone();
    added.instances.push(dirocc::scene::Instance { transform: second_cup, ..now.instances[cup].clone() });
    let wants = [
        fresh_pyramid(&scene, &env, (c, s.clone())),
        fresh_pyramid(&posed(&scene, &moved), &env, (c, s.clone())),
        fresh_pyramid(&now, &env, (c, s.clone())),
        fresh_pyramid(&removed, &env, (c, s.clone())),
        fresh_pyramid(&added, &env, (c, s.clone())),
    ];
    for (k, w) in wants.windows(2).enumerate() {
        assert_ne!(w[0].0[0], w[1].0[0], "step {} changes level 0", k + 1);
    }
    let mut r =
        Renderer::with_geometry(&gpu, &Shaders::embedded(), Geometry::Host(host), &env, c, s).expect("renderer");
    for (step, want) in wants.iter().enumerate() {
        match step {
            1 => r.set_instance_transforms(&moved).unwrap(),
            // The frame before has completed (render_frame waits): the host may write.
            2 => {
                vertices.write(bytemuck::cast_slice(&flat(&squashed))).unwrap();
                r.mark_dirty(cup).unwrap();
            }
            3 => r.remove_instance(sphere).unwrap(),
            4 => {
                let (first_index, index_count, vertex_offset, bounds) = ranges[cup_mesh];
                let draw = HostDraw {
                    transform: second_cup,
                    first_index,
                    index_count,
                    vertex_offset,
                    bounds: Some(bounds),
                    buffers: None,
                };
                assert_eq!(r.add_instance(draw).unwrap(), scene.instances.len(), "the added instance's index");
            }
            _ => {}
        }
        r.render_frame(true).unwrap();
        let got = pyramid_bits(&r.read_capture().unwrap());
        for (k, (a, b)) in got.0.iter().zip(&want.0).enumerate() {
            let diff = a.iter().zip(b).filter(|(x, y)| x != y).count();
            assert_eq!(diff, 0, "step {step}: level {k} differs in {diff} voxels");
        }
        assert_eq!(got.0.len(), want.0.len());
    }
    // Steps 1 and 2 cleared and refilled boxes (the clear's scopes), not the grid.
    for (f, t) in r.timings.iter().enumerate().skip(1) {
        let clear = t.passes.iter().find(|p| p.name == "voxel_clear").expect("voxel_clear ran");
        let boxes: Vec<&str> = clear.scopes.iter().map(|s| s.name.as_str()).collect();
        println!("frame {f}: voxel_clear {boxes:?}");
        assert!(!boxes.is_empty() && boxes.iter().all(|b| b.starts_with("box ")), "frame {f}: {boxes:?}");
    }
    let e = r.mark_dirty(scene.instances.len() + 1).expect_err("past the last instance").to_string();
    assert!(e.contains("mark_dirty") && e.contains("instances"), "{e}");
    drop(r);
    common::assert_no_validation_messages(&gpu);
}
