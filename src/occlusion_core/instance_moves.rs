//! Instances that move. `set_instance_transforms` takes every instance's
//! transform for the next frame; what changed is uploaded by that frame
//! (`instances_update`) and the voxels follow by one of three strategies
//! (`Revoxelize`), each of which leaves the pyramid equal, bit for bit, to a
//! fresh voxelization of the scene as it now stands (tests/dynamic.rs):
//!
//! - `full`: clear and voxelize everything, filter every level;
//! - `layered` (default): voxelize the instances that never moved into a
//!   static volume (again only when one moves for the first time); per
//!   frame copy the boxes of voxels the moved instances covered before and
//!   cover now (`voxel::region`) from it into level 0, draw the moving
//!   instances into them, clipped, and filter only the cells above them;
//! - `region`: clear those boxes, voxelize into them every draw that
//!   reaches them, clipped, and filter only the cells above them.
//!
//! examples/revoxelize_costs.rs measures them (docs/dynamic.md): for a
//! small and for a large mover, `layered` does 1/70 to 1/90 of `full`'s
//! voxel work; `region` matches it for the small one but redraws whatever
//! shares the large one's boxes. `layered` costs one more level-0 volume
//! (R³ bytes), made when something first moves.

use super::{OcclusionCore, Product, Voxels};
use crate::error::{Error, Result};
use crate::graph::{Access, FrameGraph, ImportState, PassKey, Queue, ResourceKey};
use crate::passes::voxelize::{Clear, Level0, VoxelizeJob, VoxelizePass};
use crate::scene_gpu::{HostDraw, SceneResources};
use crate::voxel::region::{disjoint, VoxelBox};
use glam::Mat4;

/// `--revoxelize`: how the voxels follow instances that moved.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum, serde::Serialize))]
#[cfg_attr(feature = "cli", serde(rename_all = "lowercase"))]
pub enum Revoxelize {
    /// Voxelize the whole scene again.
    Full,
    /// A static volume voxelized once, the moving instances drawn over a
    /// copy of it, both only in the voxels they covered and cover.
    #[default]
    Layered,
    /// Clear and refill only the voxels moved instances covered and cover.
    Region,
}

impl Revoxelize {
    /// The strategy's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Revoxelize::Full => "full",
            Revoxelize::Layered => "layered",
            Revoxelize::Region => "region",
        }
    }
}

/// What level 0 needs since it was last made.
#[derive(Clone, Debug)]
pub(crate) enum Dirty {
    /// Everything (never made, or a move whose bounds are not known).
    All,
    /// These voxels (possibly overlapping boxes); none: up to date.
    Boxes(Vec<VoxelBox>),
}

impl Dirty {
    /// Adds what `other` needs.
    pub(crate) fn merge(&mut self, other: Dirty) {
        match (&mut *self, other) {
            (Dirty::Boxes(a), Dirty::Boxes(b)) => a.extend(b),
            _ => *self = Dirty::All,
        }
    }
}

/// Boxes kept before they are merged (a host may move instances many times
/// between frames).
const MAX_DIRTY_BOXES: usize = 64;

impl OcclusionCore {
    /// Places every instance of the geometry the core was made with (a
    /// scene's instances, a host's draws, in their order) for the next
    /// frame. Instances whose transform is unchanged cost nothing; the voxel
    /// grid stays where it was made (`CoreSettings::voxel_bounds`): what
    /// leaves it is not voxelized. Frames in flight are unaffected.
    pub fn set_instance_transforms(&mut self, transforms: &[Mat4]) -> Result<()> {
        let n = self.geometry.scene.source_len();
        if transforms.len() != n {
            return Err(Error::Invalid(format!(
                "{} transforms for the {n} instances of the geometry",
                transforms.len()
            )));
        }
        if let Some(i) = transforms.iter().position(|m| !m.is_finite()) {
            return Err(Error::Invalid(format!("the transform of instance {i} is not finite")));
        }
        let mut voxels_changed = false;
        for (source, &m) in transforms.iter().enumerate() {
            let Some(i) = self.geometry.scene.instance_of(source) else { continue };
            let old = self.geometry.scene.transform(i);
            if old == m {
                continue;
            }
            self.geometry.scene.set_transform(i, m);
            voxels_changed |= self.mark_voxels(i, [old, m]);
        }
        self.after_voxel_marks(voxels_changed)
    }

    /// The geometry of entry `source` (as `set_instance_transforms` counts)
    /// changed in place: the host rewrote its vertices (a skinned or
    /// deformed mesh). The next frame voxelizes again the voxels of its
    /// bounds (`HostDraw::bounds`, which must hold every shape it takes;
    /// without bounds, the whole grid), and `Layered` draws it every frame
    /// from then on, as a moving instance. The host must not write the
    /// buffers while a frame that reads them is in flight.
    pub fn mark_dirty(&mut self, source: usize) -> Result<()> {
        self.mark_where_it_stands("mark_dirty", source)?;
        Ok(())
    }

    /// Marks the voxels entry `source` covers where it stands (`call` names
    /// the caller in the refusal of an index past the list); its instance,
    /// if it draws anything.
    fn mark_where_it_stands(&mut self, call: &str, source: usize) -> Result<Option<usize>> {
        let n = self.geometry.scene.source_len();
        if source >= n {
            return Err(Error::Invalid(format!("{call}({source}): the geometry has {n} instances")));
        }
        let Some(i) = self.geometry.scene.instance_of(source) else { return Ok(None) };
        let m = self.geometry.scene.transform(i);
        let changed = self.mark_voxels(i, [m, m]);
        self.after_voxel_marks(changed)?;
        Ok(Some(i))
    }

    /// Adds one of a host's draws (from the buffers `HostGeometry` gave) as
    /// a new instance after the others: the next frame voxelizes it in its
    /// bounds (the whole grid without), and it moves and deforms like the
    /// others, at the index returned in `set_instance_transforms`' list. No
    /// frame of this core may be in flight (a full instance table is
    /// replaced by one twice its size).
    pub fn add_instance(&mut self, draw: HostDraw) -> Result<usize> {
        let before = self.geometry.scene.instances.raw;
        let source = self.geometry.scene.add_host_draw(&self.gpu, &draw)?;
        if self.geometry.scene.instances.raw != before {
            // A new buffer, uploaded whole: no frame has written it.
            self.slots.states.forget(ResourceKey::Instances.name());
        }
        self.geometry.moved_once.push(false);
        let i = self.geometry.scene.instance_of(source).expect("an instance was added");
        let changed = self.mark_voxels(i, [draw.transform; 2]);
        self.after_voxel_marks(changed)?;
        Ok(source)
    }

    /// Takes entry `source` of `set_instance_transforms`' list out: the
    /// next frame voxelizes its bounds again without it (the whole grid
    /// without bounds); its index stays taken, its transform ignored.
    pub fn remove_instance(&mut self, source: usize) -> Result<()> {
        if self.mark_where_it_stands("remove_instance", source)?.is_some() {
            self.geometry.scene.remove(source);
        }
        Ok(())
    }

    /// Adds the voxels instance `i` covers under `transforms` (before and
    /// after) to what the next frame voxelizes; whether any voxel may change.
    fn mark_voxels(&mut self, i: usize, transforms: [Mat4; 2]) -> bool {
        let Some(grid) = self.geometry.voxels.as_ref().map(|v| v.grid) else { return false };
        let scene = &self.geometry.scene;
        match transforms.map(|t| scene.world_bounds(i, t)) {
            [Some(before), Some(after)] => {
                let boxes: Vec<VoxelBox> =
                    [before, after].iter().filter_map(|w| VoxelBox::of_world(&grid, w)).collect();
                if boxes.is_empty() {
                    // Outside the grid before and after: no voxel changes.
                    return false;
                }
                if let Dirty::Boxes(list) = &mut self.geometry.voxel_dirty {
                    list.extend(boxes);
                    if list.len() > MAX_DIRTY_BOXES {
                        *list = disjoint(std::mem::take(list));
                    }
                }
            }
            _ => self.geometry.voxel_dirty = Dirty::All,
        }
        if !self.geometry.moved_once[i] {
            self.geometry.moved_once[i] = true;
            self.made.static_version += 1;
        }
        true
    }

    /// After instances were marked: the next frame's voxel work.
    fn after_voxel_marks(&mut self, voxels_changed: bool) -> Result<()> {
        if voxels_changed {
            self.made.scene_version += 1;
            // Made when something first moves: a static scene never pays for it.
            if let Some(v) = self.geometry.voxels.as_mut().filter(|v| v.static_layer.is_none()) {
                if self.settings.revoxelize == Revoxelize::Layered {
                    v.static_layer = Some(VoxelizePass::create_static_layer(&self.gpu, &v.grid)?);
                }
            }
        }
        Ok(())
    }

    /// The scene's buffers in the frame, after the upload of the instances
    /// that moved since the last submitted frame (`instances_update`).
    pub(crate) fn import_scene<'a>(&'a self, g: &mut FrameGraph<'a>) -> SceneResources {
        // Uploaded with contents when made; tracked once a frame used it.
        let state = match self.slots.states.import(ResourceKey::Instances) {
            ImportState::Undefined => ImportState::Ready,
            tracked => tracked,
        };
        let ids = self.geometry.scene.import(g, state);
        if let Some(range) = self.geometry.scene.pending.clone() {
            let (offset, bytes) = self.geometry.scene.table_bytes(range);
            let instances = ids.instances;
            g.pass(PassKey::InstancesUpdate, Queue::Transfer).write(instances, Access::TransferWrite).record(
                move |cx| {
                    cx.rec.update_buffer(cx.buffer(instances), offset, bytes);
                    Ok(())
                },
            );
        }
        ids
    }

    /// Brings level 0 of the voxels up to date by the core's strategy.
    /// Returns the boxes it changed when it changed only those (the mips
    /// then need filtering only above them).
    pub(super) fn add_voxel_update<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        v: &'a Voxels,
        scene: SceneResources,
        level0: Level0,
    ) -> Option<Vec<VoxelBox>> {
        let grid = v.grid;
        let all = VoxelBox::all(&grid);
        let draws = 0..self.geometry.scene.draws.len();
        let moved = |d: &usize| self.geometry.moved_once[self.geometry.scene.draws[*d].instance as usize];
        // The boxes that changed since level 0 was made, where that is known.
        let changed = match &self.geometry.voxel_dirty {
            Dirty::Boxes(b) if self.made.ever(Product::Voxels) => Some(disjoint(b.clone())),
            _ => None,
        };
        match (self.settings.revoxelize, &v.static_layer, changed) {
            (Revoxelize::Region, _, Some(boxes)) => {
                let jobs = self.clipped_draws(draws, &boxes, &grid);
                let job = VoxelizeJob {
                    names: (PassKey::VoxelClear, PassKey::Voxelize),
                    clear: Clear::Boxes(boxes.clone()),
                    draws: jobs,
                };
                v.voxelize.add(g, &self.geometry.scene, scene, grid, level0, job);
                Some(boxes)
            }
            (Revoxelize::Layered, Some(layer), boxes) => {
                let layer_id = Level0 {
                    voxels: g.carry_image(ResourceKey::VoxelsStatic, &layer.0, &self.slots.states),
                    coverage: g.carry_image(ResourceKey::VoxelCoverageStatic, &layer.1, &self.slots.states),
                };
                match self.made.fresh(Product::StaticVoxels) {
                    Some(frame) => g.skip(
                        PassKey::VoxelizeStatic,
                        format!("no instance moved for the first time since frame {frame}"),
                    ),
                    None => {
                        let fixed = draws.clone().filter(|d| !moved(d)).map(|d| (d, all)).collect();
                        let job = VoxelizeJob {
                            names: (PassKey::VoxelClearStatic, PassKey::VoxelizeStatic),
                            clear: Clear::All,
                            draws: fixed,
                        };
                        v.voxelize.add(g, &self.geometry.scene, scene, grid, layer_id, job);
                    }
                }
                // Known boxes: only they differ from the last frame's level 0
                // (static ∪ moving there); else the whole grid.
                let region = boxes.clone().unwrap_or_else(|| vec![all]);
                let copied: Vec<([u32; 3], [u32; 3])> = region.iter().map(|b| (b.min, b.extent())).collect();
                g.pass(PassKey::VoxelCompose, Queue::Transfer)
                    .read(layer_id.voxels, Access::TransferRead)
                    .read(layer_id.coverage, Access::TransferRead)
                    .write_mips(level0.voxels, Access::TransferWrite, 0..1)
                    .write_mips(level0.coverage, Access::TransferWrite, 0..1)
                    .record(move |cx| {
                        cx.rec.copy_image(cx.image(layer_id.voxels), cx.image(level0.voxels), &copied);
                        cx.rec.copy_image(cx.image(layer_id.coverage), cx.image(level0.coverage), &copied);
                        Ok(())
                    });
                let moving = self.clipped_draws(draws.filter(moved), &region, &grid);
                let job =
                    VoxelizeJob { names: (PassKey::VoxelClear, PassKey::Voxelize), clear: Clear::None, draws: moving };
                v.voxelize.add(g, &self.geometry.scene, scene, grid, level0, job);
                boxes
            }
            _ => {
                v.voxelize.add(
                    g,
                    &self.geometry.scene,
                    scene,
                    grid,
                    level0,
                    VoxelizeJob::full(&self.geometry.scene, &grid),
                );
                None
            }
        }
    }

    /// Each of `draws` clipped to each box it reaches (a draw of unknown
    /// bounds reaches every box).
    fn clipped_draws(
        &self,
        draws: impl Iterator<Item = usize>,
        boxes: &[VoxelBox],
        grid: &crate::voxel::VoxelGrid,
    ) -> Vec<(usize, VoxelBox)> {
        let mut jobs = Vec::new();
        for d in draws {
            let instance = self.geometry.scene.draws[d].instance as usize;
            let reach = self
                .geometry
                .scene
                .world_bounds(instance, self.geometry.scene.transform(instance))
                .map(|w| VoxelBox::of_world(grid, &w));
            for b in boxes {
                if reach.is_none_or(|r| r.is_some_and(|r| r.overlaps(b))) {
                    jobs.push((d, *b));
                }
            }
        }
        jobs
    }

    /// After a submitted frame: what it uploaded and made is no longer pending.
    pub(crate) fn scene_submitted(&mut self, passes: &[crate::graph::ExecutedPass], index: u64) {
        if passes.iter().any(|p| p.name == PassKey::InstancesUpdate.name()) {
            self.geometry.scene.pending = None;
        }
        if self.made.fresh(Product::Voxels) == Some(index) {
            self.geometry.voxel_dirty = Dirty::Boxes(Vec::new());
        }
    }
}
