//! The f64 twin of `upsample.comp`: one full-resolution pixel's visibility
//! from the 2×2 trace samples around it, blended by bilinear × depth-plane ×
//! normal weights, or the sample nearest in depth alone where every weight
//! vanishes. It reads the same captured inputs the shader read, so the two
//! differ only by f32 arithmetic and the snorm16 store; near the shader's
//! two decisions (the weight sum against 1e-6, the nearest sample) f32 may
//! decide the other way, so the twin says how close it came.

use glam::DVec3;

/// What the upsample read, as captured: full-resolution positions (w = 1
/// on geometry) and normals, the trace-resolution ones, and one visibility
/// tile at the trace resolution.
pub struct UpsampleInputs<'a> {
    pub size: [u32; 2],
    pub position: &'a [[f32; 4]],
    pub normal: &'a [[f32; 4]],
    pub trace_size: [u32; 2],
    pub trace_position: &'a [[f32; 4]],
    pub trace_normal: &'a [[f32; 4]],
    /// The tile's 4 values per trace pixel.
    pub trace_values: &'a [[f32; 4]],
    /// Full-resolution pixels per trace pixel per axis.
    pub factor: u32,
    pub eye: DVec3,
    /// `upsample::DEPTH_SIGMA`: the plane distance, relative to the view
    /// distance, at which a sample's weight falls to 1/e.
    pub depth_sigma: f64,
    /// Tile 0 holds (AO, bent normal): the shader renormalizes xyz.
    pub bent_normal: bool,
}

/// One pixel of the twin.
pub struct UpsampledPixel {
    pub value: [f64; 4],
    /// Whether f32 could have decided otherwise: the weight sum within a
    /// factor 2 of the threshold, two candidates for the nearest sample
    /// within 1e-5 of the view distance, or a bent normal near zero length.
    pub near_a_decision: bool,
}

const BLEND_THRESHOLD: f64 = 1e-6;

fn v3(p: [f32; 4]) -> DVec3 {
    DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// The twin at full pixel `q`; None on background (the shader writes 1).
pub fn upsample_pixel(inp: &UpsampleInputs, q: [u32; 2]) -> Option<UpsampledPixel> {
    let i = (q[1] * inp.size[0] + q[0]) as usize;
    if inp.position[i][3] < 0.5 {
        return None;
    }
    let n = v3(inp.normal[i]).normalize();
    let pos = v3(inp.position[i]);
    let dist = pos.distance(inp.eye).max(1e-30);
    let f = inp.factor as f64;
    let u = [(q[0] as f64 + 0.5) / f - 0.5, (q[1] as f64 + 0.5) / f - 0.5];
    let i0 = [u[0].floor() as i64, u[1].floor() as i64];
    let a = [u[0] - i0[0] as f64, u[1] - i0[1] as f64];
    let mut weights = [0.0f64; 4];
    let mut taps = [0usize; 4];
    let mut gaps = [f64::INFINITY; 4];
    for k in 0..4 {
        let o = [(k & 1) as i64, (k >> 1) as i64];
        let s = [
            (i0[0] + o[0]).clamp(0, inp.trace_size[0] as i64 - 1) as u32,
            (i0[1] + o[1]).clamp(0, inp.trace_size[1] as i64 - 1) as u32,
        ];
        let t = (s[1] * inp.trace_size[0] + s[0]) as usize;
        taps[k] = t;
        if inp.trace_position[t][3] <= 0.5 {
            continue;
        }
        let sp = v3(inp.trace_position[t]);
        let plane = (sp - pos).dot(n).abs() / (dist * inp.depth_sigma);
        gaps[k] = (sp.distance(inp.eye) - dist).abs();
        let bil = (if o[0] == 1 { a[0] } else { 1.0 - a[0] }) * (if o[1] == 1 { a[1] } else { 1.0 - a[1] });
        let wn = v3(inp.trace_normal[t]).normalize().dot(n).max(0.0).powi(8);
        weights[k] = bil * (-plane * plane).exp() * wn;
    }
    let sum: f64 = weights.iter().sum();
    let mut near_a_decision = (BLEND_THRESHOLD / 2.0..BLEND_THRESHOLD * 2.0).contains(&sum);
    let blend = sum > BLEND_THRESHOLD;
    // The shader keeps the first of equal gaps (a strict `<`).
    let nearest = (0..4).filter(|&k| gaps[k].is_finite()).reduce(|b, k| if gaps[k] < gaps[b] { k } else { b });
    if !blend {
        if let Some(b) = nearest {
            near_a_decision |= (0..4).any(|k| k != b && gaps[k].is_finite() && gaps[k] - gaps[b] < 1e-5 * dist);
        }
    }
    let w: [f64; 4] = std::array::from_fn(|k| match (blend, nearest) {
        (true, _) => weights[k] / sum,
        (false, Some(b)) => (k == b) as u8 as f64,
        (false, None) => 0.0,
    });
    let mut value = [0.0f64; 4];
    for (k, &t) in taps.iter().enumerate() {
        for (c, v) in value.iter_mut().enumerate() {
            *v += w[k] * inp.trace_values[t][c] as f64;
        }
    }
    if !blend && nearest.is_none() {
        value = if inp.bent_normal { [1.0, n.x, n.y, n.z] } else { [1.0; 4] };
    }
    if inp.bent_normal {
        let b = DVec3::new(value[1], value[2], value[3]);
        let l = b.length();
        near_a_decision |= (0.5e-6..2e-6).contains(&l);
        let b = if l > 1e-6 { b / l } else { n };
        value[1..].copy_from_slice(&b.to_array());
    }
    Some(UpsampledPixel { value, near_a_decision })
}
