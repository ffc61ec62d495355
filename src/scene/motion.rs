//! What moves a scene over time: its glTF animations (`Rig`) and the
//! `--animate NODE:spin|orbit` motions for scenes without them. A `Motion`
//! gives every instance its world transform at time t; instances nothing
//! moves keep the loaded transform exactly, so the renderer sees them as
//! static.

use super::{Aabb, Scene};
use glam::{Mat4, Vec3};

/// One turn of `spin` takes this long (seconds).
pub const SPIN_PERIOD_S: f32 = 4.0;
/// One turn of `orbit` takes this long (seconds).
pub const ORBIT_PERIOD_S: f32 = 8.0;

/// A motion `--animate` adds to a node or instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Procedural {
    /// Turns about the vertical axis through its own bounds' centre.
    Spin,
    /// Circles the vertical axis through the scene bounds' centre.
    Orbit,
}

impl Procedural {
    /// Seconds per turn.
    pub fn period_s(self) -> f32 {
        match self {
            Procedural::Spin => SPIN_PERIOD_S,
            Procedural::Orbit => ORBIT_PERIOD_S,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Procedural::Spin => "spin",
            Procedural::Orbit => "orbit",
        }
    }
}

/// `--animate NODE:spin|orbit`: NODE is a glTF node name (moving the node
/// and everything below it) or an instance name (`generated:N`'s
/// "sphere 12", the default scene's "sphere").
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AnimateSpec {
    pub target: String,
    pub motion: Procedural,
}

impl std::str::FromStr for AnimateSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (target, kind) = s.rsplit_once(':').ok_or_else(|| format!("{s:?}: expected NODE:spin or NODE:orbit"))?;
        let motion = match kind {
            "spin" => Procedural::Spin,
            "orbit" => Procedural::Orbit,
            _ => return Err(format!("{s:?}: the motion {kind:?} is neither spin nor orbit")),
        };
        if target.is_empty() {
            return Err(format!("{s:?}: no node named before the ':'"));
        }
        Ok(AnimateSpec { target: target.to_string(), motion })
    }
}

/// The instances one `--animate` moves and about which point.
#[derive(Clone, Debug)]
struct Moved {
    instances: Vec<usize>,
    motion: Procedural,
    /// A point on the vertical axis it turns about.
    pivot: Vec3,
}

#[derive(Clone, Debug)]
pub struct Motion {
    /// Whether the scene's glTF animations play.
    animations: bool,
    moved: Vec<Moved>,
}

impl Motion {
    /// The scene's own animations plus `specs`. An unknown name is an error
    /// that lists some names the scene has.
    pub fn new(scene: &Scene, specs: &[AnimateSpec]) -> Result<Motion, String> {
        let mut moved = Vec::new();
        for spec in specs {
            let instances = targets(scene, &spec.target);
            if instances.is_empty() {
                let mut names: Vec<&str> = scene.rig.nodes.iter().map(|n| n.name.as_str()).collect();
                names.extend(scene.instances.iter().map(|i| i.name.as_str()));
                names.dedup();
                let shown: Vec<String> = names.iter().take(8).map(|n| format!("{n:?}")).collect();
                let more = if names.len() > 8 { format!(" and {} more", names.len() - 8) } else { String::new() };
                return Err(format!(
                    "--animate {}: the scene {} has no node or instance of that name (it has {}{more})",
                    spec.target,
                    scene.name,
                    shown.join(", ")
                ));
            }
            let pivot = match spec.motion {
                Procedural::Spin => bounds_of(scene, &instances).center(),
                Procedural::Orbit => scene.bounds().center(),
            };
            moved.push(Moved { instances, motion: spec.motion, pivot });
        }
        Ok(Motion { animations: scene.rig.animates(), moved })
    }

    /// Nothing moves.
    pub fn none() -> Motion {
        Motion { animations: false, moved: Vec::new() }
    }

    /// Whether nothing moves (every frame shows the loaded scene).
    pub fn is_static(&self) -> bool {
        !self.animations && self.moved.is_empty()
    }

    /// How long one cycle of the motion lasts, for a viewer that loops it:
    /// the longest animation, else the longest procedural turn.
    pub fn period(&self, scene: &Scene) -> f32 {
        let procedural = self.moved.iter().map(|m| m.motion.period_s()).fold(0.0, f32::max);
        if self.animations {
            scene.rig.duration().max(procedural)
        } else {
            procedural
        }
    }

    /// Every instance's world transform at time `t` (seconds).
    pub fn transforms_at(&self, scene: &Scene, t: f32) -> Vec<Mat4> {
        let mut out: Vec<Mat4> = scene.instances.iter().map(|i| i.transform).collect();
        if self.animations {
            let worlds = scene.rig.node_worlds(t);
            for (i, &node) in scene.rig.instance_node.iter().enumerate() {
                if let (Some(o), Some(&w)) = (out.get_mut(i), worlds.get(node)) {
                    *o = w;
                }
            }
        }
        for m in &self.moved {
            let angle = std::f32::consts::TAU * (t / m.motion.period_s()).fract();
            let turn =
                Mat4::from_translation(m.pivot) * Mat4::from_rotation_y(angle) * Mat4::from_translation(-m.pivot);
            for &i in &m.instances {
                out[i] = turn * out[i];
            }
        }
        out
    }

    /// The bounds of every instance over the times given: a voxel grid
    /// enclosing them holds the whole motion.
    pub fn bounds_over(&self, scene: &Scene, times: impl IntoIterator<Item = f32>) -> Aabb {
        let mut bounds = scene.bounds();
        for t in times {
            bounds = bounds.union(&scene.bounds_posed(&self.transforms_at(scene, t)));
        }
        bounds
    }
}

/// The scene with every instance placed by `transforms`.
pub fn posed(scene: &Scene, transforms: &[Mat4]) -> Scene {
    let mut s = scene.clone();
    for (inst, m) in s.instances.iter_mut().zip(transforms) {
        inst.transform = *m;
    }
    s
}

/// Instances named `name`, or under a node named `name`.
fn targets(scene: &Scene, name: &str) -> Vec<usize> {
    let rig = &scene.rig;
    let nodes: Vec<usize> = rig.nodes.iter().enumerate().filter(|(_, n)| n.name == name).map(|(i, _)| i).collect();
    (0..scene.instances.len())
        .filter(|&i| {
            scene.instances[i].name == name
                || rig.instance_node.get(i).is_some_and(|&n| nodes.iter().any(|&a| rig.descends_from(n, a)))
        })
        .collect()
}

fn bounds_of(scene: &Scene, instances: &[usize]) -> Aabb {
    let mut b = Aabb::empty();
    for &i in instances {
        let inst = &scene.instances[i];
        for p in &scene.meshes[inst.mesh].positions {
            b.extend(inst.transform.transform_point3(Vec3::from(*p)));
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::procedural::default_scene;

    #[test]
    fn spin_turns_an_instance_about_its_own_centre_and_leaves_the_rest() {
        let scene = default_scene();
        let spec: AnimateSpec = "sphere:spin".parse().unwrap();
        let motion = Motion::new(&scene, &[spec]).unwrap();
        assert!(!motion.is_static());
        let i = scene.instances.iter().position(|i| i.name == "sphere").unwrap();
        let quarter = motion.transforms_at(&scene, SPIN_PERIOD_S / 4.0);
        for (k, m) in quarter.iter().enumerate() {
            if k != i {
                assert_eq!(*m, scene.instances[k].transform, "instance {k} moved");
            }
        }
        // The centre stays; a point 1 m east of it ends 1 m north (−Z).
        let c = bounds_of(&scene, &[i]).center();
        let old = scene.instances[i].transform;
        let local = old.inverse().transform_point3(c + Vec3::X);
        let moved = quarter[i].transform_point3(local);
        assert!(moved.abs_diff_eq(c - Vec3::Z, 1e-5), "{moved} vs {}", c - Vec3::Z);
        assert_eq!(motion.transforms_at(&scene, 0.0)[i], old);
    }

    #[test]
    fn bad_specs_and_unknown_names_are_refused() {
        assert!("sphere".parse::<AnimateSpec>().unwrap_err().contains("NODE:spin"));
        assert!("sphere:wobble".parse::<AnimateSpec>().unwrap_err().contains("wobble"));
        assert!(":spin".parse::<AnimateSpec>().is_err());
        // Names may hold ':' (the motion is after the last one).
        assert_eq!("a:b:orbit".parse::<AnimateSpec>().unwrap().target, "a:b");
        let scene = default_scene();
        let err = Motion::new(&scene, &["teapot:spin".parse().unwrap()]).unwrap_err();
        assert!(err.contains("teapot") && err.contains("\"sphere\""), "{err}");
    }

    #[test]
    fn a_scene_without_motion_is_static_and_posed_as_loaded() {
        let scene = default_scene();
        let motion = Motion::new(&scene, &[]).unwrap();
        assert!(motion.is_static());
        let loaded: Vec<Mat4> = scene.instances.iter().map(|i| i.transform).collect();
        assert_eq!(motion.transforms_at(&scene, 3.7), loaded);
    }
}
