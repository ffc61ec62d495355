//! How a G-buffer encodes depth and normals: the host states it, the passes
//! that read the G-buffer (`position_from_depth`, `gbuffer_downsample`,
//! `upsample`, `resolve`) decode it in `shaders/gbuffer_conventions.glsl`,
//! which reads the words `push_words` packs. dirocc's own G-buffer is the
//! default: forward depth, float xyz normals.

use ash::vk;

/// Which end of the depth range is near.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DepthConvention {
    /// 0 at the near plane, 1 at the far plane; background at 1.
    #[default]
    Forward,
    /// Reverse-Z: 1 at the near plane, 0 at the far plane (or at infinity);
    /// background at 0. The view matrix is the reversed one the G-buffer was
    /// drawn with.
    Reversed,
}

/// How a texel of the normal image holds the world normal; each channel `t`
/// is first mapped to `t · multiply + add` (1, 0 for float images; 2, −1 for
/// UNORM images storing n · ½ + ½).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NormalEncoding {
    /// The normal's xyz in rgb (normalized by the core).
    Xyz {
        /// Each channel's scale.
        multiply: f32,
        /// Added after the scale.
        add: f32,
    },
    /// Octahedral: rg hold the normal's octahedral map in −1..1 (Cigolle et
    /// al. 2014), which needs only two channels.
    Octahedral {
        /// Each channel's scale.
        multiply: f32,
        /// Added after the scale.
        add: f32,
    },
}

impl Default for NormalEncoding {
    fn default() -> Self {
        NormalEncoding::Xyz { multiply: 1.0, add: 0.0 }
    }
}

impl NormalEncoding {
    /// The channels the encoding reads.
    pub fn channels(self) -> u32 {
        match self {
            NormalEncoding::Xyz { .. } => 3,
            NormalEncoding::Octahedral { .. } => 2,
        }
    }

    fn multiply_add(self) -> (f32, f32) {
        match self {
            NormalEncoding::Xyz { multiply, add } | NormalEncoding::Octahedral { multiply, add } => (multiply, add),
        }
    }

    /// The normal a texel decodes to (unit length), as the shaders decode it.
    pub fn decode(self, texel: [f32; 4]) -> glam::Vec3 {
        let (m, a) = self.multiply_add();
        let t = texel.map(|c| c * m + a);
        let n = match self {
            NormalEncoding::Xyz { .. } => glam::Vec3::new(t[0], t[1], t[2]),
            NormalEncoding::Octahedral { .. } => octahedral_decode([t[0], t[1]]),
        };
        n.normalize_or(glam::Vec3::Y)
    }
}

/// The octahedral map of a unit vector, in −1..1 (what a host writes).
pub fn octahedral_encode(n: glam::Vec3) -> [f32; 2] {
    let n = n / (n.x.abs() + n.y.abs() + n.z.abs());
    let sign = |v: f32| if v >= 0.0 { 1.0 } else { -1.0 };
    if n.z >= 0.0 {
        [n.x, n.y]
    } else {
        [(1.0 - n.y.abs()) * sign(n.x), (1.0 - n.x.abs()) * sign(n.y)]
    }
}

/// The inverse of `octahedral_encode` (not normalized).
pub fn octahedral_decode(e: [f32; 2]) -> glam::Vec3 {
    let sign = |v: f32| if v >= 0.0 { 1.0 } else { -1.0 };
    let z = 1.0 - e[0].abs() - e[1].abs();
    if z >= 0.0 {
        glam::Vec3::new(e[0], e[1], z)
    } else {
        glam::Vec3::new((1.0 - e[1].abs()) * sign(e[0]), (1.0 - e[0].abs()) * sign(e[1]), z)
    }
}

/// A G-buffer's depth and normal conventions.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct GBufferConventions {
    /// Which end of the depth range is near.
    pub depth: DepthConvention,
    /// How a normal texel holds the normal.
    pub normal: NormalEncoding,
}

/// `gbuffer_conventions.glsl`'s flag bits.
const REVERSED_DEPTH: u32 = 1;
const OCTAHEDRAL: u32 = 2;

impl GBufferConventions {
    /// The `gbuffer` words of each reading shader's push block: flags, then
    /// the normal's multiply and add as f32 bits.
    pub fn push_words(&self) -> [u32; 4] {
        let mut flags = 0;
        if self.depth == DepthConvention::Reversed {
            flags |= REVERSED_DEPTH;
        }
        if let NormalEncoding::Octahedral { .. } = self.normal {
            flags |= OCTAHEDRAL;
        }
        let (m, a) = self.normal.multiply_add();
        [flags, m.to_bits(), a.to_bits(), 0]
    }

    /// What is wrong with the conventions themselves, if anything.
    pub fn check(&self) -> Result<(), String> {
        let (m, a) = self.normal.multiply_add();
        if !(m.is_finite() && a.is_finite() && m != 0.0) {
            return Err(format!("the normal encoding's multiply {m} and add {a} must be finite, multiply non-zero"));
        }
        Ok(())
    }
}

/// The depth formats the core samples (the host's view of a depth/stencil
/// image must have the DEPTH aspect only), and a float colour image holding
/// depth.
pub fn depth_format_ok(format: vk::Format) -> bool {
    crate::gpu::format_aspects(format).contains(vk::ImageAspectFlags::DEPTH) || format == vk::Format::R32_SFLOAT
}

/// The channels a normal image of `format` has, where it is sampled as
/// floats (float, UNORM and SNORM formats); None for formats the decode
/// cannot read (integer, sRGB, depth, compressed).
pub fn normal_format_channels(format: vk::Format) -> Option<u32> {
    use vk::Format as F;
    Some(match format {
        F::R16G16B16A16_SFLOAT
        | F::R32G32B32A32_SFLOAT
        | F::R16G16B16A16_UNORM
        | F::R16G16B16A16_SNORM
        | F::R8G8B8A8_UNORM
        | F::R8G8B8A8_SNORM
        | F::B8G8R8A8_UNORM
        | F::A2B10G10R10_UNORM_PACK32
        | F::A2R10G10B10_UNORM_PACK32
        | F::B10G11R11_UFLOAT_PACK32 => 3,
        F::R16G16_SFLOAT | F::R32G32_SFLOAT | F::R16G16_UNORM | F::R16G16_SNORM | F::R8G8_UNORM | F::R8G8_SNORM => 2,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn octahedral_round_trips_every_octant_and_the_poles() {
        let mut dirs = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
        for i in 0..200 {
            let (u, v) = ((i as f32 * 0.618_034).fract(), (i as f32 * 0.754_877).fract());
            let z = 1.0 - 2.0 * u;
            let r = (1.0 - z * z).sqrt();
            let phi = std::f32::consts::TAU * v;
            dirs.push(Vec3::new(r * phi.cos(), r * phi.sin(), z));
        }
        let enc = NormalEncoding::Octahedral { multiply: 1.0, add: 0.0 };
        for n in dirs {
            let e = octahedral_encode(n);
            assert!(e[0].abs() <= 1.0 && e[1].abs() <= 1.0, "{n}: {e:?}");
            let back = enc.decode([e[0], e[1], 0.0, 0.0]);
            // A few f32 ulps through the division and the normalize.
            assert!((back - n).length() < 1e-6, "{n} -> {e:?} -> {back}");
        }
    }

    #[test]
    fn unorm_multiply_add_decodes_the_half_offset() {
        let n = Vec3::new(0.48, -0.6, 0.64).normalize();
        let t = [n.x * 0.5 + 0.5, n.y * 0.5 + 0.5, n.z * 0.5 + 0.5, 1.0];
        let back = NormalEncoding::Xyz { multiply: 2.0, add: -1.0 }.decode(t);
        assert!((back - n).length() < 1e-6);
        assert!(GBufferConventions { normal: NormalEncoding::Xyz { multiply: 0.0, add: 0.0 }, ..Default::default() }
            .check()
            .is_err());
    }
}
