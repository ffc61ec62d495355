//! glTF node animations, sampled as the glTF 2.0 specification defines
//! (§3.11 "Animations", Appendix C "Interpolation"): per channel, keyframe
//! times in seconds and a translation, rotation or scale per keyframe.
//! Before the first keyframe and after the last a channel holds its end
//! value; STEP holds keyframe k's value on [t_k, t_k+1); LINEAR
//! interpolates translations and scales linearly and rotations by slerp
//! along the shorter arc; CUBICSPLINE is the cubic Hermite spline through
//! (in-tangent, value, out-tangent) triplets, tangents scaled by the
//! keyframe interval (rotations normalized after).
//!
//! Morph-target weights are not read: the voxelizer moves whole nodes.

use glam::{Quat, Vec3};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    Step,
    Linear,
    CubicSpline,
}

/// What a channel animates, with one value per keyframe (three, as
/// in-tangent, value, out-tangent, under CUBICSPLINE).
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    Translation(Vec<Vec3>),
    Rotation(Vec<Quat>),
    Scale(Vec<Vec3>),
}

/// A channel's value at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sample {
    Translation(Vec3),
    Rotation(Quat),
    Scale(Vec3),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    /// Index of the target node in the file.
    pub node: usize,
    pub times: Vec<f32>,
    pub interpolation: Interpolation,
    pub values: Values,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Animation {
    pub name: String,
    pub channels: Vec<Channel>,
}

impl Animation {
    /// The last keyframe time of any channel.
    pub fn duration(&self) -> f32 {
        self.channels.iter().filter_map(|c| c.times.last().copied()).fold(0.0, f32::max)
    }
}

/// The keyframe interval holding `t`: (k, s) with t between t_k and
/// t_k+1 at fraction s; clamped to the ends (k = last, s = 0 after).
fn interval(times: &[f32], t: f32) -> (usize, f32) {
    let last = times.len() - 1;
    if t <= times[0] || last == 0 {
        return (0, 0.0);
    }
    if t >= times[last] {
        return (last, 0.0);
    }
    // times[k] ≤ t < times[k + 1]
    let k = times.partition_point(|&x| x <= t) - 1;
    (k, (t - times[k]) / (times[k + 1] - times[k]))
}

/// Cubic Hermite spline between v0 and v1 with tangents scaled by dt.
fn hermite<T>(v0: T, b0: T, v1: T, a1: T, s: f32, dt: f32) -> T
where
    T: std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    let (s2, s3) = (s * s, s * s * s);
    v0 * (2.0 * s3 - 3.0 * s2 + 1.0)
        + b0 * ((s3 - 2.0 * s2 + s) * dt)
        + v1 * (-2.0 * s3 + 3.0 * s2)
        + a1 * ((s3 - s2) * dt)
}

fn slerp_short(a: Quat, b: Quat, s: f32) -> Quat {
    let b = if a.dot(b) < 0.0 { -b } else { b };
    a.slerp(b, s).normalize()
}

/// Keyframe k's value, or its blend with keyframe `next` at fraction s.
/// `cubic`: the values are CUBICSPLINE triplets (keyframe k's is 3k + 1).
fn blend<T>(
    v: &[T],
    (k, next, s, dt): (usize, usize, f32, f32),
    mode: Interpolation,
    cubic: bool,
    linear: fn(T, T, f32) -> T,
) -> T
where
    T: Copy + std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    match mode {
        Interpolation::Step => v[if cubic { 3 * k + 1 } else { k }],
        Interpolation::Linear => linear(v[k], v[next], s),
        Interpolation::CubicSpline => hermite(v[3 * k + 1], v[3 * k + 2], v[3 * next + 1], v[3 * next], s, dt),
    }
}

impl Channel {
    /// The channel's value at time `t` (seconds).
    pub fn sample(&self, t: f32) -> Sample {
        let (k, s) = interval(&self.times, t);
        let next = (k + 1).min(self.times.len() - 1);
        let at = (k, next, s, self.times[next] - self.times[k]);
        let cubic = self.interpolation == Interpolation::CubicSpline;
        // On a keyframe (and past the ends) every mode holds its value.
        let mode = if s == 0.0 { Interpolation::Step } else { self.interpolation };
        match &self.values {
            Values::Translation(v) => Sample::Translation(blend(v, at, mode, cubic, Vec3::lerp)),
            Values::Scale(v) => Sample::Scale(blend(v, at, mode, cubic, Vec3::lerp)),
            Values::Rotation(q) => Sample::Rotation(blend(q, at, mode, cubic, slerp_short).normalize()),
        }
    }
}

/// Reads every animation of a document. Errors name the animation and
/// channel and what is wrong: keyframe times that are not finite or not
/// increasing, value counts that do not match the times, quaternions that
/// are not finite or zero.
#[cfg(feature = "loaders")]
pub fn read(document: &gltf::Document, buffers: &[Vec<u8>]) -> Result<Vec<Animation>, String> {
    use gltf::animation::util::ReadOutputs;
    let mut out = Vec::new();
    for (ai, anim) in document.animations().enumerate() {
        let name = anim.name().map(str::to_string).unwrap_or_else(|| format!("animation {ai}"));
        let mut channels = Vec::new();
        for (ci, channel) in anim.channels().enumerate() {
            let what = |e: String| format!("{name}, channel {ci}: {e}");
            if channel.target().property() == gltf::animation::Property::MorphTargetWeights {
                continue; // Morph weights move no node.
            }
            check_counts(&channel).map_err(what)?;
            let reader = channel.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
            let times: Vec<f32> = reader.read_inputs().ok_or_else(|| what("no keyframe times".into()))?.collect();
            let values = match reader.read_outputs() {
                Some(ReadOutputs::Translations(v)) => Values::Translation(v.map(Vec3::from).collect()),
                Some(ReadOutputs::Scales(v)) => Values::Scale(v.map(Vec3::from).collect()),
                Some(ReadOutputs::Rotations(v)) => Values::Rotation(v.into_f32().map(Quat::from_array).collect()),
                // Morph weights move no node.
                Some(ReadOutputs::MorphTargetWeights(_)) => continue,
                None => return Err(what("no keyframe values".into())),
            };
            let interpolation = match channel.sampler().interpolation() {
                gltf::animation::Interpolation::Step => Interpolation::Step,
                gltf::animation::Interpolation::Linear => Interpolation::Linear,
                gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
            };
            let c = Channel { node: channel.target().node().index(), times, interpolation, values };
            check(&c).map_err(what)?;
            channels.push(c);
        }
        out.push(Animation { name, channels });
    }
    Ok(out)
}

/// The accessors' counts, from the file's numbers before anything is read:
/// a sparse time accessor of 4e8 keyframes with two stored took 6.1 GB and
/// 21 s to be refused as "keyframe times must increase". Times a sparse
/// accessor does not store are 0, so more than one unstored time cannot
/// increase; the values must be one (three for cubic splines) per time.
#[cfg(feature = "loaders")]
fn check_counts(channel: &gltf::animation::Channel) -> Result<(), String> {
    let (input, output) = (channel.sampler().input(), channel.sampler().output());
    let stored = input.view().map_or(0, |_| input.count()) + input.sparse().map_or(0, |s| s.count());
    if input.count() > stored + 1 {
        return Err(format!(
            "{} keyframe times of which {stored} are stored: the others are 0, so the times cannot increase",
            input.count()
        ));
    }
    let per = if channel.sampler().interpolation() == gltf::animation::Interpolation::CubicSpline { 3 } else { 1 };
    if output.count() != per * input.count() {
        return Err(format!("{} values for {} keyframes ({per} each)", output.count(), input.count()));
    }
    Ok(())
}

#[cfg(feature = "loaders")]
fn check(c: &Channel) -> Result<(), String> {
    if c.times.is_empty() {
        return Err("no keyframes".into());
    }
    if let Some(i) = c.times.iter().position(|t| !t.is_finite()) {
        return Err(format!("keyframe time {i} is {}", c.times[i]));
    }
    if let Some(i) = c.times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(format!("keyframe times must increase: {} then {}", c.times[i], c.times[i + 1]));
    }
    let per = if c.interpolation == Interpolation::CubicSpline { 3 } else { 1 };
    let (count, finite) = match &c.values {
        Values::Translation(v) | Values::Scale(v) => (v.len(), v.iter().all(|x| x.is_finite())),
        Values::Rotation(q) => (q.len(), q.iter().all(|x| x.is_finite() && x.length() > 1e-6)),
    };
    if count != per * c.times.len() {
        return Err(format!("{count} values for {} keyframes ({per} each)", c.times.len()));
    }
    if !finite {
        return Err("a value is not finite (or a rotation is zero)".into());
    }
    Ok(())
}

#[cfg(all(test, feature = "loaders"))]
mod tests {
    use super::*;

    /// A hand-made file: node 0 moves (LINEAR) and turns (LINEAR, the second
    /// key stored as −q), node 1 scales (STEP) and eases (CUBICSPLINE with
    /// zero tangents). `times` replaces the first channel's keyframe times.
    fn file(times: [f32; 3]) -> Vec<u8> {
        let half = std::f32::consts::FRAC_PI_4;
        let q90 = Quat::from_rotation_y(2.0 * half);
        let floats: Vec<f32> = [
            times.to_vec(),
            vec![0.0, 1.0],
            vec![0.0, 2.0],
            vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 2.0, 0.0],
            vec![0.0, 0.0, 0.0, 1.0, -q90.x, -q90.y, -q90.z, -q90.w],
            vec![1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0],
            // in-tangent, value, out-tangent at t = 0, then at t = 2
            vec![0.0; 3].into_iter().chain([0.0; 6]).chain([0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]).collect(),
        ]
        .concat();
        let bytes: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
        let data = base64_encode(&bytes);
        let acc = |offset: usize, count: usize, ty: &str, minmax: &str| {
            format!(
                r#"{{"bufferView":0,"byteOffset":{offset},"componentType":5126,"count":{count},"type":"{ty}"{minmax}}}"#
            )
        };
        let mm = |a: f32, b: f32| format!(r#","min":[{a}],"max":[{b}]"#);
        let accessors = [
            acc(0, 3, "SCALAR", &mm(times[0], times[2])),
            acc(12, 2, "SCALAR", &mm(0.0, 1.0)),
            acc(20, 2, "SCALAR", &mm(0.0, 2.0)),
            acc(28, 3, "VEC3", ""),
            acc(64, 2, "VEC4", ""),
            acc(96, 3, "VEC3", ""),
            acc(132, 6, "VEC3", ""),
        ]
        .join(",");
        format!(
            r#"{{"asset":{{"version":"2.0"}},"nodes":[{{}},{{}}],
            "buffers":[{{"byteLength":{len},"uri":"data:application/octet-stream;base64,{data}"}}],
            "bufferViews":[{{"buffer":0,"byteLength":{len}}}],
            "accessors":[{accessors}],
            "animations":[{{"name":"hand","samplers":[
                {{"input":0,"output":3,"interpolation":"LINEAR"}},
                {{"input":1,"output":4,"interpolation":"LINEAR"}},
                {{"input":0,"output":5,"interpolation":"STEP"}},
                {{"input":2,"output":6,"interpolation":"CUBICSPLINE"}}],
              "channels":[
                {{"sampler":0,"target":{{"node":0,"path":"translation"}}}},
                {{"sampler":1,"target":{{"node":0,"path":"rotation"}}}},
                {{"sampler":2,"target":{{"node":1,"path":"scale"}}}},
                {{"sampler":3,"target":{{"node":1,"path":"translation"}}}}]}}]}}"#,
            len = bytes.len()
        )
        .into_bytes()
    }

    fn base64_encode(bytes: &[u8]) -> String {
        const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut out = String::new();
        for c in bytes.chunks(3) {
            let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
            for i in 0..4 {
                out.push(if i <= c.len() { ABC[(n >> (18 - 6 * i) & 63) as usize] as char } else { '=' });
            }
        }
        out
    }

    fn load(times: [f32; 3]) -> Result<Vec<Animation>, String> {
        let gltf::Gltf { document, blob } = gltf::Gltf::from_slice(&file(times)).map_err(|e| e.to_string())?;
        let buffers = super::super::gltf_load::buffers_of(std::path::Path::new("animation.gltf"), &document, blob)
            .map_err(|e| e.to_string())?;
        read(&document, &buffers)
    }

    fn close(a: Sample, b: Sample) -> bool {
        match (a, b) {
            (Sample::Translation(x), Sample::Translation(y)) | (Sample::Scale(x), Sample::Scale(y)) => {
                x.abs_diff_eq(y, 1e-6)
            }
            // q and −q are the same rotation.
            (Sample::Rotation(x), Sample::Rotation(y)) => x.dot(y).abs() > 1.0 - 1e-6,
            _ => false,
        }
    }

    #[test]
    fn sampling_follows_the_gltf_specification() {
        let anims = load([0.0, 1.0, 2.0]).unwrap();
        assert_eq!(anims.len(), 1);
        let a = &anims[0];
        assert_eq!((a.name.as_str(), a.channels.len(), a.duration()), ("hand", 4, 2.0));
        let t = |x: f32, y: f32, z: f32| Sample::Translation(Vec3::new(x, y, z));
        let sc = |v: f32| Sample::Scale(Vec3::splat(v));
        let rot = |deg: f32| Sample::Rotation(Quat::from_rotation_y(deg.to_radians()));
        let cases: [(usize, f32, Sample); 16] = [
            // LINEAR translation: clamped before and after, lerp between.
            (0, -1.0, t(0.0, 0.0, 0.0)),
            (0, 0.5, t(0.5, 0.0, 0.0)),
            (0, 1.0, t(1.0, 0.0, 0.0)),
            (0, 1.5, t(1.0, 1.0, 0.0)),
            (0, 9.0, t(1.0, 2.0, 0.0)),
            // LINEAR rotation: slerp along the shorter arc although the key is −q.
            (1, 0.5, rot(45.0)),
            (1, 0.25, rot(22.5)),
            (1, 3.0, rot(90.0)),
            // STEP: a key's value holds until the next key.
            (2, 0.999, sc(1.0)),
            (2, 1.0, sc(2.0)),
            (2, 1.999, sc(2.0)),
            (2, 2.5, sc(3.0)),
            // CUBICSPLINE with zero tangents: x = 2 (3s² − 2s³), s = t / 2.
            (3, 0.5, t(2.0 * (3.0 * 0.0625 - 2.0 * 0.015625), 0.0, 0.0)),
            (3, 1.0, t(1.0, 0.0, 0.0)),
            (3, 2.0, t(2.0, 0.0, 0.0)),
            (3, -5.0, t(0.0, 0.0, 0.0)),
        ];
        for (c, time, want) in cases {
            let got = a.channels[c].sample(time);
            assert!(close(got, want), "channel {c} at t = {time}: {got:?}, want {want:?}");
        }
    }

    #[test]
    fn bad_keyframes_are_refused_with_the_channel_named() {
        let err = load([0.0, 2.0, 1.0]).unwrap_err();
        assert!(err.contains("hand, channel 0") && err.contains("must increase"), "{err}");
        let err = load([0.0, f32::NAN, 2.0]).unwrap_err();
        assert!(err.contains("channel 0"), "{err}");
    }
}
