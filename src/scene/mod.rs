//! Scenes: meshes in object space, instanced by world transforms. Objects
//! stay separate (not flattened into one vertex soup) so that later passes
//! can re-voxelize only what moved and upload per-instance transforms.
//! World space is right-handed, +Y up, metres (glTF).

mod aabb;
pub mod animation;
#[cfg(feature = "loaders")]
mod gltf_load;
mod mesh;
pub mod motion;
pub mod procedural;
pub mod rig;

pub use crate::error::SceneError;
use glam::{Mat3, Mat4, Vec3};
use std::path::Path;

pub use aabb::Aabb;
pub use mesh::smooth_normals;

/// Triangle mesh in object space. `normals` has one unit vector per
/// position; `indices` holds whole triangles, counter-clockwise seen from
/// the side the face normal points to.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// The mesh's name in its file (or its generator's).
    pub name: String,
    /// Object-space vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Unit vertex normals, one per position.
    pub normals: Vec<[f32; 3]>,
    /// Three per triangle, into `positions`.
    pub indices: Vec<u32>,
}

/// One placed copy of a mesh: one per (glTF node, primitive).
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    /// The node's name.
    pub name: String,
    /// Index into `Scene::meshes`.
    pub mesh: usize,
    /// Object → world.
    pub transform: Mat4,
    /// Linear RGBA base colour (the radiance output's albedo).
    pub base_color: [f32; 4],
}

impl Instance {
    /// A mirroring transform turns counter-clockwise triangles clockwise;
    /// rasterizer state and `world_triangles` must undo that (glTF §3.7.4).
    pub fn flips_winding(&self) -> bool {
        self.transform.determinant() < 0.0
    }

    /// Inverse transpose of the upper 3x3, for transforming normals (not
    /// finite for a singular transform, e.g. a zero scale).
    pub fn normal_matrix(&self) -> Mat3 {
        Mat3::from_mat4(self.transform).inverse().transpose()
    }
}

/// Triangle meshes placed in the world: what the core voxelizes (through
/// `Geometry::Scene`) and the CLI draws.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The file or generator it came from.
    pub name: String,
    /// The meshes, each placed by any number of instances.
    pub meshes: Vec<Mesh>,
    /// The placed copies, in draw order.
    pub instances: Vec<Instance>,
    /// The file's first camera node, if any: the view the scene was made for.
    pub view: Option<SceneView>,
    /// The file's node tree and animations (empty for scenes built in code).
    pub rig: rig::Rig,
}

/// A glTF perspective camera placed in the world (it looks down its local −Z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneView {
    /// The camera's position.
    pub eye: Vec3,
    /// Unit viewing direction and up vector.
    pub forward: Vec3,
    /// Unit up vector.
    pub up: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
}

impl Scene {
    /// Loads a `.glb` or `.gltf` file: the default scene (or the first one),
    /// with node transforms composed down the hierarchy. Only triangle-list
    /// primitives are kept; others are skipped with a warning.
    /// A scene by name: `generated:N` (about N triangles, see
    /// `procedural::generated`) or a glTF path.
    pub fn from_spec(spec: &str) -> Result<Scene, SceneError> {
        if let Some(n) = spec.strip_prefix("generated:") {
            let max = procedural::MAX_GENERATED_TRIANGLES;
            let error = |reason: String| SceneError::Generated { spec: spec.to_string(), reason };
            let count = n
                .trim()
                .parse::<usize>()
                .map_err(|e| error(format!("generated:N needs a triangle count from 0 to {max}: {e}")))?;
            if count > max {
                return Err(error(format!("generated:N makes at most {max} triangles, not {count}")));
            }
            return Ok(procedural::generated(count));
        }
        Scene::load(Path::new(spec))
    }

    /// A glTF 2.0 file (.gltf or .glb) as a scene.
    #[cfg(feature = "loaders")]
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        gltf_load::load(path)
    }

    /// Without the feature `loaders` this build reads no glTF: refused by
    /// name (a host hands its own geometry to the core).
    #[cfg(not(feature = "loaders"))]
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        Err(SceneError::Parse {
            path: path.to_path_buf(),
            reason: "this build has no glTF loader (enable the dirocc feature `loaders`)".into(),
        })
    }

    /// The built-in test scene; see [`procedural::default_scene`].
    pub fn default_scene() -> Scene {
        procedural::default_scene()
    }

    /// World-space bounds over every vertex of every instance.
    pub fn bounds(&self) -> Aabb {
        self.bounds_with(self.instances.iter().map(|i| i.transform))
    }

    /// The bounds with each instance placed by `transforms[i]` instead.
    pub fn bounds_posed(&self, transforms: &[Mat4]) -> Aabb {
        self.bounds_with(transforms.iter().copied())
    }

    fn bounds_with(&self, transforms: impl Iterator<Item = Mat4>) -> Aabb {
        let mut bounds = Aabb::empty();
        for (inst, m) in self.instances.iter().zip(transforms) {
            if let Some(mesh) = self.meshes.get(inst.mesh) {
                for p in &mesh.positions {
                    bounds.extend(m.transform_point3(Vec3::from(*p)));
                }
            }
        }
        bounds
    }

    /// Triangles drawn, counting each instance of a mesh.
    pub fn triangle_count(&self) -> usize {
        self.instances.iter().filter_map(|inst| self.meshes.get(inst.mesh)).map(Mesh::triangle_count).sum()
    }

    /// Every triangle in world space with the index of its instance, wound
    /// counter-clockwise around its outward side even under mirroring
    /// transforms.
    pub fn world_triangles(&self) -> Vec<([Vec3; 3], usize)> {
        let mut out = Vec::with_capacity(self.triangle_count());
        for (index, inst) in self.instances.iter().enumerate() {
            let Some(mesh) = self.meshes.get(inst.mesh) else {
                continue;
            };
            let world = |i: u32| {
                let p = mesh.positions.get(i as usize)?;
                Some(inst.transform.transform_point3(Vec3::from(*p)))
            };
            let flip = inst.flips_winding();
            for tri in mesh.indices.chunks_exact(3) {
                // Out-of-range indices only arise in hand-built meshes (the
                // loader rejects them); such a triangle is dropped.
                let (Some(a), Some(b), Some(c)) = (world(tri[0]), world(tri[1]), world(tri[2])) else {
                    continue;
                };
                out.push((if flip { [a, c, b] } else { [a, b, c] }, index));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests;
