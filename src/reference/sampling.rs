//! Random numbers and hemisphere sampling for the reference. One PCG32
//! stream per pixel, seeded from (seed, pixel), so an image is the same
//! whatever the thread count or the order rows are traced in.

use crate::hemisphere::frame::tangent_frame;
use glam::DVec3;
use std::f64::consts::{PI, TAU};

/// PCG32 (O'Neill's XSH-RR output over a 64-bit LCG).
pub struct Pcg32 {
    state: u64,
    inc: u64,
}

impl Pcg32 {
    pub fn new(seed: u64, stream: u64) -> Pcg32 {
        let mut rng = Pcg32 { state: 0, inc: (splitmix(stream ^ 0x9e37_79b9_7f4a_7c15) << 1) | 1 };
        rng.next_u32();
        rng.state = rng.state.wrapping_add(splitmix(seed));
        rng.next_u32();
        rng
    }

    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        xorshifted.rotate_right((old >> 59) as u32)
    }

    /// Uniform in [0, 1), 53 bits from two draws.
    pub fn next_f64(&mut self) -> f64 {
        let hi = (self.next_u32() as u64) << 21;
        let lo = (self.next_u32() >> 11) as u64;
        (hi | lo) as f64 / (1u64 << 53) as f64
    }

    pub fn uniforms<const N: usize>(&mut self) -> [f64; N] {
        std::array::from_fn(|_| self.next_f64())
    }
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Cosine-distributed direction about unit `n` (density cos θ / π).
pub fn cosine_direction(n: DVec3, u: [f64; 2]) -> DVec3 {
    let r = u[0].sqrt();
    let phi = TAU * u[1];
    let local = DVec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u[0]).max(0.0).sqrt());
    tangent_frame(n).to_world(local).normalize()
}

pub fn cosine_pdf(cos: f64) -> f64 {
    cos.max(0.0) / PI
}

/// Power heuristic (β = 2) weight of strategy `a` against `b`.
pub fn power_heuristic(a: f64, b: f64) -> f64 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 {
        a2 / (a2 + b2)
    } else {
        0.0
    }
}
