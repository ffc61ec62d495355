//! Procedural geometry: the built-in default scene and the shapes tests
//! build their own scenes from. All faces are counter-clockwise seen from
//! the side their normal points to, as in glTF.

use super::{Instance, Mesh, Scene};
use glam::{Mat4, Quat, Vec2, Vec3};
use std::f32::consts::{FRAC_PI_4, PI, TAU};

/// Which side of a closed shape its faces look at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Facing {
    Outward,
    /// For enclosures seen from inside (e.g. a closed room around a camera).
    Inward,
}

/// Axis-aligned box, flat-shaded: 6 faces of 4 unshared vertices.
pub fn box_mesh(name: &str, center: Vec3, half_extents: Vec3, facing: Facing) -> Mesh {
    let mut mesh = Mesh::empty(name);
    push_box_faces(&mut mesh, center, half_extents, facing, true);
    mesh
}

/// Flat grid of `cells[0]` x `cells[1]` quads in the XZ plane at y = 0,
/// centred on the origin, `size` metres along x and z, facing +Y. Zero
/// cell counts are raised to 1.
pub fn quad_grid(name: &str, size: Vec2, cells: [u32; 2]) -> Mesh {
    let (nx, nz) = (cells[0].max(1), cells[1].max(1));
    let vertex = |i: u32, j: u32| {
        let x = (i as f32 / nx as f32 - 0.5) * size.x;
        let z = (j as f32 / nz as f32 - 0.5) * size.y;
        [x, 0.0, z]
    };
    let mut positions = Vec::with_capacity(((nx + 1) * (nz + 1)) as usize);
    for i in 0..=nx {
        for j in 0..=nz {
            positions.push(vertex(i, j));
        }
    }
    let id = |i: u32, j: u32| i * (nz + 1) + j;
    let mut indices = Vec::with_capacity((nx * nz * 6) as usize);
    for i in 0..nx {
        for j in 0..nz {
            // Going +z then +x turns counter-clockwise seen from +Y.
            let (a, b, c, d) = (id(i, j), id(i, j + 1), id(i + 1, j + 1), id(i + 1, j));
            indices.extend_from_slice(&[a, b, c, a, c, d]);
        }
    }
    Mesh { name: name.to_string(), normals: vec![[0.0, 1.0, 0.0]; positions.len()], positions, indices }
}

/// Sphere centred on the origin with smooth normals; `segments` around the
/// Y axis (at least 3) and `rings` from pole to pole (at least 2). The
/// triangles that would be degenerate at the poles are left out.
pub fn uv_sphere(name: &str, radius: f32, segments: u32, rings: u32) -> Mesh {
    let (segments, rings) = (segments.max(3), rings.max(2));
    let mut mesh = Mesh::empty(name);
    for r in 0..=rings {
        let theta = PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = TAU * s as f32 / segments as f32;
            // phi turns counter-clockwise seen from +Y, so that
            // (down the meridian) x (along phi) points outward.
            let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
            mesh.positions.push((n * radius).to_array());
            mesh.normals.push(n.normalize().to_array());
        }
    }
    let id = |r: u32, s: u32| r * (segments + 1) + s;
    for r in 0..rings {
        for s in 0..segments {
            let (a, b, c, d) = (id(r, s), id(r + 1, s), id(r + 1, s + 1), id(r, s + 1));
            if r != 0 {
                mesh.indices.extend_from_slice(&[a, b, d]);
            }
            if r != rings - 1 {
                mesh.indices.extend_from_slice(&[b, c, d]);
            }
        }
    }
    mesh
}

/// Open-topped box with walls and floor `wall` thick, standing on y = 0,
/// centred in x and z: outer size `outer` (x, height, z). Watertight: the
/// outer shell, the inner shell (facing in) and a rim joining them share
/// their edges, with no T-junctions.
pub fn cup_mesh(name: &str, outer: Vec3, wall: f32) -> Mesh {
    let half = Vec3::new(outer.x * 0.5, outer.y * 0.5, outer.z * 0.5);
    let wall = wall.clamp(0.0, half.x.min(half.z).min(outer.y) * 0.9);
    let inner_half = Vec3::new(half.x - wall, (outer.y - wall) * 0.5, half.z - wall);
    let mut mesh = Mesh::empty(name);
    push_box_faces(&mut mesh, Vec3::new(0.0, half.y, 0.0), half, Facing::Outward, false);
    let inner_center = Vec3::new(0.0, wall + inner_half.y, 0.0);
    push_box_faces(&mut mesh, inner_center, inner_half, Facing::Inward, false);

    let y = outer.y;
    // Rectangle corners counter-clockwise seen from +Y.
    let ring =
        |hx: f32, hz: f32| [Vec3::new(-hx, y, -hz), Vec3::new(-hx, y, hz), Vec3::new(hx, y, hz), Vec3::new(hx, y, -hz)];
    let (o, i) = (ring(half.x, half.z), ring(inner_half.x, inner_half.z));
    for k in 0..4 {
        let k1 = (k + 1) % 4;
        mesh.push_quad([i[k], o[k], o[k1], i[k1]], Vec3::Y);
    }
    mesh
}

fn push_box_faces(mesh: &mut Mesh, center: Vec3, half: Vec3, facing: Facing, with_top: bool) {
    // (normal axis, u axis, v axis) with u x v = +normal axis.
    let frames = [(Vec3::X, Vec3::Y, Vec3::Z), (Vec3::Y, Vec3::Z, Vec3::X), (Vec3::Z, Vec3::X, Vec3::Y)];
    for (axis, u, v) in frames {
        for sign in [1.0f32, -1.0] {
            if !with_top && axis == Vec3::Y && sign > 0.0 {
                continue;
            }
            // Swapping u and v for the negative face keeps u x v = normal.
            let (u, v) = if sign > 0.0 { (u, v) } else { (v, u) };
            let n = axis * sign;
            let face = center + n * half.dot(axis);
            let (du, dv) = (u * half.dot(u), v * half.dot(v));
            let corners = [face - du - dv, face + du - dv, face + du + dv, face - du + dv];
            match facing {
                Facing::Outward => mesh.push_quad(corners, n),
                Facing::Inward => {
                    let [a, b, c, d] = corners;
                    mesh.push_quad([a, d, c, b], -n);
                }
            }
        }
    }
}

/// About 4 m of objects on an 8 m ground: a cup (concave), a stack of two
/// boxes (the upper one turned 45°), a thin wall and a sphere. Each object
/// is one mesh placed by its instance transform.
pub fn default_scene() -> Scene {
    let mut stack = box_mesh("box_stack", Vec3::new(0.0, 0.3, 0.0), Vec3::new(0.5, 0.3, 0.5), Facing::Outward);
    let top = box_mesh("top", Vec3::ZERO, Vec3::new(0.3, 0.25, 0.3), Facing::Outward);
    stack.append(
        &top.transformed(Mat4::from_rotation_translation(Quat::from_rotation_y(FRAC_PI_4), Vec3::new(0.0, 0.85, 0.0))),
    );

    let objects = [
        (quad_grid("ground", Vec2::splat(8.0), [16, 16]), Vec3::ZERO, [0.8, 0.8, 0.8]),
        (cup_mesh("cup", Vec3::new(1.2, 0.8, 1.2), 0.08), Vec3::new(-1.3, 0.0, 0.6), [0.8, 0.3, 0.25]),
        (stack, Vec3::new(1.4, 0.0, 0.8), [0.3, 0.45, 0.8]),
        (
            box_mesh("thin_wall", Vec3::new(0.0, 0.75, 0.0), Vec3::new(1.0, 0.75, 0.025), Facing::Outward),
            Vec3::new(0.0, 0.0, -1.0),
            [0.75, 0.75, 0.7],
        ),
        (uv_sphere("sphere", 0.5, 48, 24), Vec3::new(0.1, 0.5, 0.9), [0.8, 0.8, 0.8]),
    ];

    let mut scene = Scene {
        name: "default".to_string(),
        meshes: Vec::new(),
        instances: Vec::new(),
        view: None,
        rig: Default::default(),
    };
    for (mesh, at, rgb) in objects {
        scene.instances.push(Instance {
            name: mesh.name.clone(),
            mesh: scene.meshes.len(),
            transform: Mat4::from_translation(at),
            base_color: [rgb[0], rgb[1], rgb[2], 1.0],
        });
        scene.meshes.push(mesh);
    }
    scene
}

/// Most triangles `generated:N` builds: about 9,000 sphere instances, each a
/// draw and an instance-table entry (the paper's 267,000 is 121 of them).
/// The count comes from the command line, so it is bounded before anything
/// is allocated.
pub const MAX_GENERATED_TRIANGLES: usize = 20_000_000;

/// A benchmark scene of about `triangles` triangles: a square field of
/// spheres (one shared mesh, instanced) on a ground plane. Timings against
/// triangle count use it (`--scene generated:267000`, the paper's count).
pub fn generated(triangles: usize) -> Scene {
    let sphere = uv_sphere("sphere", 0.45, 48, 24);
    let per_sphere = sphere.triangle_count().max(1);
    let ground = quad_grid("ground", Vec2::splat(1.0), [4, 4]);
    let count = triangles.saturating_sub(ground.triangle_count()).div_ceil(per_sphere).max(1);
    let side = (count as f64).sqrt().ceil() as usize;
    let extent = side as f32 * 1.2;
    let mut scene = Scene {
        name: format!("generated:{triangles}"),
        meshes: vec![ground, sphere],
        instances: Vec::new(),
        view: None,
        rig: Default::default(),
    };
    scene.instances.push(Instance {
        name: "ground".into(),
        mesh: 0,
        transform: Mat4::from_scale(Vec3::new(extent + 1.0, 1.0, extent + 1.0)),
        base_color: [0.8, 0.8, 0.8, 1.0],
    });
    for i in 0..count {
        let (x, z) = ((i % side) as f32, (i / side) as f32);
        let at = Vec3::new((x + 0.5) * 1.2 - extent * 0.5, 0.5, (z + 0.5) * 1.2 - extent * 0.5);
        let tint = 0.5 + 0.4 * ((i * 7919) % 11) as f32 / 10.0;
        scene.instances.push(Instance {
            name: format!("sphere {i}"),
            mesh: 1,
            transform: Mat4::from_translation(at),
            base_color: [tint, 0.6, 1.0 - tint * 0.5, 1.0],
        });
    }
    scene
}

/// A scene of meshes, each placed once by its transform, white: how tests
/// and the hard cases build the geometry they reason about.
pub fn scene_of(name: &str, parts: Vec<(Mesh, Mat4)>) -> Scene {
    let mut scene =
        Scene { name: name.into(), meshes: Vec::new(), instances: Vec::new(), view: None, rig: Default::default() };
    for (mesh, transform) in parts {
        scene.instances.push(Instance {
            name: mesh.name.clone(),
            mesh: scene.meshes.len(),
            transform,
            base_color: [1.0; 4],
        });
        scene.meshes.push(mesh);
    }
    scene
}

/// Unconnected triangles as one mesh at the origin.
pub fn triangle_soup(name: &str, triangles: &[[Vec3; 3]]) -> Scene {
    let positions: Vec<[f32; 3]> = triangles.iter().flat_map(|t| t.map(|p| p.to_array())).collect();
    let indices = (0..positions.len() as u32).collect();
    scene_of(name, vec![(Mesh::new(name, positions, indices), Mat4::IDENTITY)])
}
