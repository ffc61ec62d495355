use super::Mesh;
use glam::{Mat3, Mat4, Vec3};

/// Fallback for vertices whose normal cannot be determined: up is the
/// least surprising direction for shading and for cone tracing.
pub(crate) const FALLBACK_NORMAL: [f32; 3] = [0.0, 1.0, 0.0];

/// Area-weighted vertex normals: the unnormalized cross product of each
/// triangle is its normal times twice its area, so summing them weights
/// large faces more. Vertices touched only by degenerate triangles (or by
/// none) get +Y. Out-of-range indices are ignored.
pub fn smooth_normals(positions: &[[f32; 3]], indices: &[u32]) -> Vec<[f32; 3]> {
    let mut sums = vec![Vec3::ZERO; positions.len()];
    for tri in indices.chunks_exact(3) {
        let idx = [tri[0] as usize, tri[1] as usize, tri[2] as usize];
        if idx.iter().any(|&i| i >= positions.len()) {
            continue;
        }
        let [a, b, c] = idx.map(|i| Vec3::from(positions[i]));
        let n = (b - a).cross(c - a);
        if n.is_finite() {
            for i in idx {
                sums[i] += n;
            }
        }
    }
    sums.into_iter().map(unit_or_fallback).collect()
}

pub(crate) fn unit_or_fallback(n: Vec3) -> [f32; 3] {
    let len = n.length();
    if len > 1e-20 && len.is_finite() {
        (n / len).to_array()
    } else {
        FALLBACK_NORMAL
    }
}

impl Mesh {
    /// A mesh with area-weighted smooth normals.
    pub fn new(name: &str, positions: Vec<[f32; 3]>, indices: Vec<u32>) -> Mesh {
        let normals = smooth_normals(&positions, &indices);
        Mesh { name: name.to_string(), positions, normals, indices }
    }

    pub fn empty(name: &str) -> Mesh {
        Mesh { name: name.to_string(), positions: Vec::new(), normals: Vec::new(), indices: Vec::new() }
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// The mesh baked through `m`: normals by the inverse transpose, and
    /// the winding reversed under mirroring so faces keep pointing out.
    pub fn transformed(&self, m: Mat4) -> Mesh {
        let normal_m = Mat3::from_mat4(m).inverse().transpose();
        let mut indices = self.indices.clone();
        if m.determinant() < 0.0 {
            for tri in indices.chunks_exact_mut(3) {
                tri.swap(1, 2);
            }
        }
        Mesh {
            name: self.name.clone(),
            positions: self.positions.iter().map(|p| m.transform_point3(Vec3::from(*p)).to_array()).collect(),
            normals: self.normals.iter().map(|n| unit_or_fallback(normal_m * Vec3::from(*n))).collect(),
            indices,
        }
    }

    /// Appends `other`'s geometry, re-basing its indices.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }

    /// Pushes a planar quad given counter-clockwise as seen from `normal`.
    pub fn push_quad(&mut self, corners: [Vec3; 4], normal: Vec3) {
        let base = self.positions.len() as u32;
        let n = unit_or_fallback(normal);
        for c in corners {
            self.positions.push(c.to_array());
            self.normals.push(n);
        }
        self.indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_normals_weight_by_area_and_fall_back_to_up() {
        // Two triangles sharing vertex 0: a big one facing +Z, a small one
        // facing +X. The shared normal leans towards +Z.
        let positions =
            vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, -0.1], [0.0, 0.1, 0.0], [5.0, 5.0, 5.0]];
        let indices = vec![0, 1, 2, 0, 3, 4, 5, 5, 5, 0, 1, 99];
        let n = smooth_normals(&positions, &indices);
        let n0 = Vec3::from(n[0]);
        assert!((n0.length() - 1.0).abs() < 1e-6);
        assert!(n0.z > 0.9 && n0.x > 0.0, "{n0}");
        assert_eq!(n[1], [0.0, 0.0, 1.0]);
        assert_eq!(n[5], FALLBACK_NORMAL);
    }

    #[test]
    fn mirroring_keeps_faces_outward() {
        let mut quad = Mesh::empty("q");
        quad.push_quad([Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y], Vec3::Z);
        let mirrored = quad.transformed(Mat4::from_scale(Vec3::new(1.0, 1.0, -1.0)));
        let p = |i: u32| Vec3::from(mirrored.positions[mirrored.indices[i as usize] as usize]);
        let face = (p(1) - p(0)).cross(p(2) - p(0));
        let stored = Vec3::from(mirrored.normals[0]);
        assert_eq!(stored, Vec3::NEG_Z);
        assert!(face.dot(stored) > 0.0);
    }

    #[test]
    fn append_rebases_indices() {
        let mut a = Mesh::new("a", vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], vec![0, 1, 2]);
        let b = a.clone();
        a.append(&b);
        assert_eq!(a.indices, vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(a.triangle_count(), 2);
        assert_eq!(a.normals.len(), a.positions.len());
    }
}
