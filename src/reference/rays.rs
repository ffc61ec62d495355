//! Exact visibility against the scene's triangles: a compressed 8-wide BVH
//! (obvhs' CWBVH) over every world-space triangle, queried with any-hit
//! shadow rays. f32 like the G-buffer it starts from; the start offset
//! below is what keeps a ray from hitting the surface it leaves.

use crate::scene::Scene;
use glam::{DVec3, Vec3, Vec3A};
use obvhs::cwbvh::{builder::build_cwbvh_from_tris, CwBvh};
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

/// Ray start offset along the normal, as a fraction of the scene's bounding
/// diagonal. The G-buffer position is an interpolated f32 (error ~1e-7 of
/// its magnitude) and its normal a half float, so a ray started exactly on
/// the surface can hit its own triangle; 1e-5 of the diagonal (40 µm in a
/// 4 m room, 1/400 of a 256³ voxel) clears that and is far below any
/// feature the tracer resolves.
pub const RAY_OFFSET: f64 = 1e-5;

pub struct SceneRays {
    /// None for a scene without triangles: nothing occludes.
    bvh: Option<CwBvh>,
    /// In BVH order: `triangles[i]` is the primitive the traversal calls `i`.
    triangles: Vec<Triangle>,
    /// Distance along the normal at which rays start (world units).
    pub offset: f64,
    pub triangle_count: usize,
}

impl SceneRays {
    pub fn new(scene: &Scene) -> SceneRays {
        let tris: Vec<[Vec3; 3]> = scene.world_triangles().into_iter().map(|(t, _)| t).collect();
        SceneRays::from_triangles(&tris)
    }

    pub fn from_triangles(tris: &[[Vec3; 3]]) -> SceneRays {
        let triangles: Vec<Triangle> = tris
            .iter()
            .filter(|t| (t[1] - t[0]).cross(t[2] - t[0]).length_squared() > 0.0)
            .map(|t| Triangle { v0: t[0].into(), v1: t[1].into(), v2: t[2].into() })
            .collect();
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for t in tris.iter().flatten() {
            lo = lo.min(*t);
            hi = hi.max(*t);
        }
        let diagonal = if tris.is_empty() { 1.0 } else { (hi - lo).length() as f64 };
        let offset = RAY_OFFSET * diagonal.max(1e-6);
        let triangle_count = triangles.len();
        if triangles.is_empty() {
            return SceneRays { bvh: None, triangles, offset, triangle_count };
        }
        let bvh = build_cwbvh_from_tris(&triangles, BvhBuildParams::medium_build(), &mut Default::default());
        // Reordered so the traversal's primitive ids index it directly (the
        // builder may reference a split triangle more than once).
        let ordered = bvh.primitive_indices.iter().map(|&i| triangles[i as usize]).collect();
        SceneRays { bvh: Some(bvh), triangles: ordered, offset, triangle_count }
    }

    /// Whether a ray from `origin` along unit `dir` hits a triangle before `t_max`.
    pub fn occluded(&self, origin: DVec3, dir: DVec3, t_max: f64) -> bool {
        let Some(bvh) = &self.bvh else { return false };
        let ray = Ray::new(Vec3A::from(origin.as_vec3()), Vec3A::from(dir.as_vec3()), 0.0, t_max as f32);
        !bvh.ray_traverse_miss(ray, |r, id| self.triangles[id].intersect(r))
    }

    /// Distance to the nearest hit, if any.
    pub fn closest(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        let bvh = self.bvh.as_ref()?;
        let ray = Ray::new_inf(Vec3A::from(origin.as_vec3()), Vec3A::from(dir.as_vec3()));
        let mut hit = RayHit::none();
        bvh.ray_traverse(ray, &mut hit, |r, id| self.triangles[id].intersect(r)).then_some(hit.t as f64)
    }

    /// Whether the ray leaving surface point `x` (normal `n`) along `dir` escapes to the sky.
    pub fn sees_sky(&self, x: DVec3, n: DVec3, dir: DVec3) -> bool {
        !self.occluded(x + n * self.offset, dir, f64::INFINITY)
    }
}
