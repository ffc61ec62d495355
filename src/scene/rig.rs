//! A glTF file's node tree and animations, kept beside the flattened
//! instances so a pose at time t gives every instance its world transform
//! again (`Rig::world_transforms`). Nodes no channel animates keep the
//! file's matrix, composed in the loader's order, so the pose at any time of
//! a file without animations is the loaded transforms bit for bit.

use super::animation::{Animation, Sample};
use glam::{Mat4, Quat, Vec3};

/// One glTF node: its parent and its local transform as the file gives it.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    pub name: String,
    pub parent: Option<usize>,
    /// The file's local matrix (a TRS node's composed matrix).
    pub matrix: Mat4,
    /// The same as translation, rotation, scale: what channels replace.
    pub translation: Vec3,
    pub rotation: Quat,
    pub scale: Vec3,
}

/// Empty for scenes built in code: their instances do not move unless a
/// `Motion` moves them by name.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rig {
    /// Indexed as in the file.
    pub nodes: Vec<Node>,
    /// The node each of the scene's instances belongs to.
    pub instance_node: Vec<usize>,
    pub animations: Vec<Animation>,
}

impl Rig {
    /// Whether any animation has a channel.
    pub fn animates(&self) -> bool {
        self.animations.iter().any(|a| !a.channels.is_empty())
    }

    /// The longest animation's duration in seconds (0 without animations).
    pub fn duration(&self) -> f32 {
        self.animations.iter().map(Animation::duration).fold(0.0, f32::max)
    }

    /// Whether `node` is `ancestor` or lies below it.
    pub fn descends_from(&self, mut node: usize, ancestor: usize) -> bool {
        loop {
            if node == ancestor {
                return true;
            }
            match self.nodes.get(node).and_then(|n| n.parent) {
                Some(p) => node = p,
                None => return false,
            }
        }
    }

    /// Every node's world transform with all animations played at time `t`
    /// (seconds; clamped to each channel's keyframes).
    pub fn node_worlds(&self, t: f32) -> Vec<Mat4> {
        // Channels replace parts of the node's own TRS.
        let mut trs: Vec<Option<(Vec3, Quat, Vec3)>> = vec![None; self.nodes.len()];
        for channel in self.animations.iter().flat_map(|a| &a.channels) {
            let Some(node) = self.nodes.get(channel.node) else { continue };
            let (t0, r0, s0) = trs[channel.node].unwrap_or((node.translation, node.rotation, node.scale));
            trs[channel.node] = Some(match channel.sample(t) {
                Sample::Translation(v) => (v, r0, s0),
                Sample::Rotation(q) => (t0, q, s0),
                Sample::Scale(v) => (t0, r0, v),
            });
        }
        // Parents precede children nowhere in particular in the file; each
        // node is composed once, after its parent (the tree is checked
        // acyclic when loaded).
        let mut world: Vec<Option<Mat4>> = vec![None; self.nodes.len()];
        for start in 0..self.nodes.len() {
            let mut chain = vec![start];
            while let Some(p) = self.nodes[*chain.last().unwrap()].parent.filter(|&p| world[p].is_none()) {
                chain.push(p);
            }
            for &n in chain.iter().rev() {
                if world[n].is_some() {
                    continue;
                }
                let local = match trs[n] {
                    Some((t, r, s)) => Mat4::from_scale_rotation_translation(s, r, t),
                    None => self.nodes[n].matrix,
                };
                let parent = self.nodes[n].parent.and_then(|p| world[p]).unwrap_or(Mat4::IDENTITY);
                world[n] = Some(parent * local);
            }
        }
        world.into_iter().map(|m| m.unwrap_or(Mat4::IDENTITY)).collect()
    }
}
