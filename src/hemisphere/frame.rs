//! The minimal rotation taking +Y to n, as a frame: local (x, y, z) ↦ world
//! (t, b, n), i.e. local z is the normal.
//!
//! With k = 1/(1+n_y): t = (1 − k n_x², −n_x, −k n_x n_z),
//! b = (k n_x n_z, n_z, k n_z² − 1). Smooth everywhere except n = −Y.
//!
//! Near −Y, 1 + n_y cancels catastrophically in floating point; for unit n
//! it equals (n_x² + n_z²)/(1 − n_y), which does not, so k is computed that
//! way for n_y < 0. Only when s² = n_x² + n_z² < `FRAME_EPS` (within about
//! 1e-10 rad of −Y, where k would overflow) does the frame fall back to the
//! fixed t = +X, b = +Z (the limit approached along +X... and −Z; the frame
//! is singular there, so any fixed choice is a jump for some direction).

use glam::DVec3;

/// s² = n_x² + n_z² below which n counts as −Y (see module docs).
pub const FRAME_EPS: f64 = 1e-20;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub t: DVec3,
    pub b: DVec3,
    pub n: DVec3,
}

impl Frame {
    /// Local (x, y, z), z along the normal, to world.
    pub fn to_world(&self, local: DVec3) -> DVec3 {
        self.t * local.x + self.b * local.y + self.n * local.z
    }

    pub fn to_local(&self, world: DVec3) -> DVec3 {
        DVec3::new(self.t.dot(world), self.b.dot(world), self.n.dot(world))
    }
}

pub fn tangent_frame(n: DVec3) -> Frame {
    let s2 = n.x * n.x + n.z * n.z;
    if n.y < 0.0 && s2 < FRAME_EPS {
        return Frame { t: DVec3::X, b: DVec3::Z, n };
    }
    let k = if n.y >= 0.0 { 1.0 / (1.0 + n.y) } else { (1.0 - n.y) / s2 };
    Frame {
        t: DVec3::new(1.0 - k * n.x * n.x, -n.x, -k * n.x * n.z),
        b: DVec3::new(k * n.x * n.z, n.z, k * n.z * n.z - 1.0),
        n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_orthonormal(f: &Frame, tol: f64) {
        for (a, b) in [(f.t, f.b), (f.b, f.n), (f.n, f.t)] {
            assert!(a.dot(b).abs() < tol, "{f:?}");
        }
        for v in [f.t, f.b, f.n] {
            assert!((v.length() - 1.0).abs() < tol, "{f:?}");
        }
        assert!((f.t.cross(f.b) - f.n).length() < tol, "right-handed, t × b = n: {f:?}");
    }

    #[test]
    fn up_is_the_identity_rotation() {
        let f = tangent_frame(DVec3::Y);
        assert_eq!((f.t, f.b), (DVec3::X, -DVec3::Z));
        assert_eq!(f.to_world(DVec3::Z), DVec3::Y);
    }

    #[test]
    fn frames_are_orthonormal_everywhere_including_near_minus_y() {
        let mut dirs = vec![DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z];
        for e in 1..=12 {
            let s = 10f64.powi(-e);
            for (x, z) in [(s, 0.0), (0.0, s), (-s, s), (s * 0.3, -s)] {
                dirs.push(DVec3::new(x, -1.0, z).normalize());
            }
        }
        for i in 0..2000 {
            let a = i as f64 * 2.399963;
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / 2000.0;
            let r = (1.0 - y * y).sqrt();
            dirs.push(DVec3::new(r * a.cos(), y, r * a.sin()));
        }
        for n in dirs {
            // The fixed fallback is off by at most sqrt(FRAME_EPS) = 1e-10.
            check_orthonormal(&tangent_frame(n), 2e-10);
        }
    }

    #[test]
    fn the_frame_is_the_minimal_rotation() {
        // Axis-angle check: rotating +Y by angle acos(n_y) about normalize(Y × n) gives n,
        // and the same rotation carries +X to t.
        for n in [DVec3::new(0.3, 0.5, -0.81).normalize(), DVec3::new(-0.9, -0.2, 0.1).normalize()] {
            let axis = DVec3::Y.cross(n).normalize();
            let q = glam::DQuat::from_axis_angle(axis, n.y.acos());
            let f = tangent_frame(n);
            assert!((q * DVec3::Y - n).length() < 1e-12);
            assert!((q * DVec3::X - f.t).length() < 1e-12);
            assert!((q * DVec3::Z + f.b).length() < 1e-12, "b = −R·Z (local y)");
        }
    }
}
