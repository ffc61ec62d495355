//! Deterministic unit vectors spread over the sphere (xorshift): the
//! normals tests and the hard cases check at, chosen by no one.

use glam::DVec3;

pub fn spread_normals(count: usize, seed: u64) -> Vec<DVec3> {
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
            DVec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}
