//! Graph compilation: validate the declarations, cull what reaches no sink,
//! and derive the minimal synchronization2 barriers and layout transitions.
//! Pure Rust on plain data; the executor only replays what this decides.
//!
//! Order is declaration order: a read sees the latest earlier write, so every
//! dependency points backwards and declaration order is already topological.

use super::desc::{GraphDesc, ResourceId, SubState};
pub use crate::error::GraphError;
use ash::vk;
use std::collections::BTreeMap;
use std::ops::Range;

#[derive(Clone, Debug, PartialEq)]
pub struct Barrier {
    pub resource: ResourceId,
    pub mips: Range<u32>,
    pub src_stages: vk::PipelineStageFlags2,
    pub src_access: vk::AccessFlags2,
    pub dst_stages: vk::PipelineStageFlags2,
    pub dst_access: vk::AccessFlags2,
    pub old_layout: vk::ImageLayout,
    pub new_layout: vk::ImageLayout,
}

#[derive(Clone, Debug)]
pub struct CompiledPass {
    pub index: usize,
    /// Barriers to record before each step of the pass.
    pub step_barriers: Vec<Vec<Barrier>>,
}

#[derive(Clone, Debug, PartialEq)]
/// A pass left out of a frame, and why.
pub struct Culled {
    /// The pass's name.
    pub name: String,
    /// Why it was left out (its product is fresh, no sink reads it, ...).
    pub reason: String,
}

#[derive(Clone, Debug)]
pub struct Compiled {
    pub passes: Vec<CompiledPass>,
    pub culled: Vec<Culled>,
    /// After the last pass: make host-readback resources visible to the CPU.
    pub final_barriers: Vec<Barrier>,
    /// State of every resource after the frame (imports carry it to the next).
    pub final_states: Vec<Vec<SubState>>,
    /// (writer pass, reader pass, resource) data dependencies among kept passes.
    pub edges: Vec<(usize, usize, ResourceId)>,
}

impl Compiled {
    pub fn barrier_count(&self) -> usize {
        self.passes.iter().flat_map(|p| &p.step_barriers).map(Vec::len).sum::<usize>() + self.final_barriers.len()
    }
}

pub fn compile(desc: &GraphDesc) -> Result<Compiled, GraphError> {
    validate(desc)?;
    let (keep, culled) = cull(desc);
    let edges = check_defined(desc, &keep)?;
    let mut states: Vec<Vec<SubState>> = desc.resources.iter().map(|r| r.initial.clone()).collect();
    let mut passes = Vec::new();
    for (index, pass) in desc.passes.iter().enumerate().filter(|(i, _)| keep[*i]) {
        let step_barriers = pass.steps.iter().map(|step| step_barriers(desc, &mut states, &step.uses)).collect();
        passes.push(CompiledPass { index, step_barriers });
    }
    let mut final_barriers = Vec::new();
    for (id, r) in desc.resources.iter().enumerate().filter(|(_, r)| r.host_readback) {
        for (mip, st) in states[id].iter_mut().enumerate() {
            if !st.write_stages.is_empty() {
                final_barriers.push(Barrier {
                    resource: ResourceId(id),
                    mips: mip as u32..mip as u32 + 1,
                    src_stages: st.write_stages,
                    src_access: st.write_access,
                    dst_stages: vk::PipelineStageFlags2::HOST,
                    dst_access: vk::AccessFlags2::HOST_READ,
                    old_layout: st.layout,
                    new_layout: st.layout,
                });
                st.visible_stages |= vk::PipelineStageFlags2::HOST;
                st.visible_access |= vk::AccessFlags2::HOST_READ;
            }
        }
        let _ = r;
    }
    let keep_edges = edges.into_iter().filter(|(w, r, _)| keep[*w] && keep[*r]).collect();
    Ok(Compiled { passes, culled, final_barriers: merge(final_barriers), final_states: states, edges: keep_edges })
}

fn validate(desc: &GraphDesc) -> Result<(), GraphError> {
    let mut resource_names = std::collections::HashSet::new();
    for r in &desc.resources {
        // Transients and carried states are keyed by name.
        if !resource_names.insert(r.name.as_str()) {
            return Err(GraphError::DuplicateResource(r.name.clone()));
        }
    }
    let mut names = std::collections::HashSet::new();
    for pass in &desc.passes {
        if !names.insert(pass.name.as_str()) {
            return Err(GraphError::DuplicatePass(pass.name.clone()));
        }
        for (s, step) in pass.steps.iter().enumerate() {
            for (i, u) in step.uses.iter().enumerate() {
                let Some(r) = desc.resources.get(u.resource.0) else {
                    return Err(GraphError::UnknownResource { pass: pass.name.clone(), id: u.resource.0 });
                };
                let levels = r.kind.subresources();
                if u.mips.start >= u.mips.end || u.mips.end > levels {
                    return Err(GraphError::OutOfRange {
                        pass: pass.name.clone(),
                        resource: r.name.clone(),
                        range: u.mips.clone(),
                        levels,
                    });
                }
                for v in &step.uses[..i] {
                    let overlap = v.resource == u.resource && v.mips.start < u.mips.end && u.mips.start < v.mips.end;
                    let layouts_clash = r.kind.is_image() && v.access.layout() != u.access.layout();
                    let clash = v.access != u.access && (v.access.writes() || u.access.writes() || layouts_clash);
                    if overlap && clash {
                        return Err(GraphError::Conflict {
                            pass: pass.name.clone(),
                            step: s,
                            resource: r.name.clone(),
                            mip: u.mips.start.max(v.mips.start),
                            first: format!("{:?}", v.access),
                            second: format!("{:?}", u.access),
                        });
                    }
                }
            }
        }
    }
    Ok(())
}

/// Every read must see defined contents; returns the data-flow edges.
fn check_defined(desc: &GraphDesc, keep: &[bool]) -> Result<Vec<(usize, usize, ResourceId)>, GraphError> {
    let mut writer: Vec<Vec<Option<usize>>> = desc.resources.iter().map(|r| vec![None; r.initial.len()]).collect();
    let mut defined: Vec<Vec<bool>> =
        desc.resources.iter().map(|r| r.initial.iter().map(|s| s.initialized).collect()).collect();
    let mut edges = Vec::new();
    for (p, pass) in desc.passes.iter().enumerate().filter(|(p, _)| keep[*p]) {
        for step in &pass.steps {
            for u in step.uses.iter().filter(|u| u.access.reads()) {
                for mip in u.mips.clone() {
                    if !defined[u.resource.0][mip as usize] {
                        return Err(GraphError::ReadBeforeWrite {
                            pass: pass.name.clone(),
                            resource: desc.resources[u.resource.0].name.clone(),
                            mip,
                        });
                    }
                    if let Some(w) = writer[u.resource.0][mip as usize] {
                        if w != p && !edges.contains(&(w, p, u.resource)) {
                            edges.push((w, p, u.resource));
                        }
                    }
                }
            }
            for u in step.uses.iter().filter(|u| u.access.writes()) {
                for mip in u.mips.clone() {
                    defined[u.resource.0][mip as usize] = true;
                    writer[u.resource.0][mip as usize] = Some(p);
                }
            }
        }
    }
    Ok(edges)
}

/// Backward liveness over subresources, starting from the exported ones.
fn cull(desc: &GraphDesc) -> (Vec<bool>, Vec<Culled>) {
    let mut needed: Vec<Vec<bool>> =
        desc.resources.iter().map(|r| vec![r.export || r.host_readback; r.initial.len()]).collect();
    let mut keep = vec![false; desc.passes.len()];
    for (p, pass) in desc.passes.iter().enumerate().rev() {
        let uses = || pass.steps.iter().flat_map(|s| &s.uses);
        let produces = uses().any(|u| u.access.writes() && u.mips.clone().any(|m| needed[u.resource.0][m as usize]));
        keep[p] = pass.side_effect || produces;
        if !keep[p] {
            continue;
        }
        for step in pass.steps.iter().rev() {
            for u in step.uses.iter().filter(|u| u.access.writes() && !u.access.reads()) {
                for m in u.mips.clone() {
                    needed[u.resource.0][m as usize] = false;
                }
            }
            for u in step.uses.iter().filter(|u| u.access.reads()) {
                for m in u.mips.clone() {
                    needed[u.resource.0][m as usize] = true;
                }
            }
        }
    }
    let culled = desc
        .passes
        .iter()
        .zip(&keep)
        .filter(|(_, k)| !**k)
        .map(|(pass, _)| {
            let mut outs: Vec<&str> = pass
                .steps
                .iter()
                .flat_map(|s| &s.uses)
                .filter(|u| u.access.writes())
                .map(|u| desc.resources[u.resource.0].name.as_str())
                .collect();
            outs.sort_unstable();
            outs.dedup();
            Culled {
                name: pass.name.clone(),
                reason: format!("its outputs ({}) reach no sink: no kept pass reads them", outs.join(", ")),
            }
        })
        .collect();
    (keep, culled)
}

/// One step's barriers. Uses of the same subresource within the step are
/// merged first: barriers inside one vkCmdPipelineBarrier2 are unordered, so
/// a transition and a second barrier for the same mip must not be split.
fn step_barriers(desc: &GraphDesc, states: &mut [Vec<SubState>], uses: &[super::desc::Use]) -> Vec<Barrier> {
    #[derive(Default)]
    struct Combined {
        stages: vk::PipelineStageFlags2,
        access: vk::AccessFlags2,
        layout: vk::ImageLayout,
        writes: bool,
        reads: bool,
    }
    let mut combined: BTreeMap<(ResourceId, u32), Combined> = BTreeMap::new();
    for u in uses {
        for mip in u.mips.clone() {
            let c = combined.entry((u.resource, mip)).or_default();
            c.stages |= u.access.stages();
            c.access |= u.access.access();
            c.layout = u.access.layout();
            c.writes |= u.access.writes();
            c.reads |= u.access.reads();
        }
    }
    let mut out = Vec::new();
    for ((res, mip), c) in combined {
        let is_image = desc.resources[res.0].kind.is_image();
        let st = &mut states[res.0][mip as usize];
        let layout = if is_image { c.layout } else { vk::ImageLayout::UNDEFINED };
        let transition = is_image && st.layout != layout;
        let barrier = |src_stages, src_access, dst_stages, dst_access, old_layout| Barrier {
            resource: res,
            mips: mip..mip + 1,
            src_stages,
            src_access,
            dst_stages,
            dst_access,
            old_layout,
            new_layout: layout,
        };
        if c.writes || transition {
            let src_stages = st.write_stages | st.read_stages;
            if !src_stages.is_empty() || transition {
                // A pure write may discard the old contents: UNDEFINED is cheaper.
                let old = if c.reads { st.layout } else { vk::ImageLayout::UNDEFINED };
                let old = if transition { old } else { st.layout };
                out.push(barrier(src_stages, st.write_access, c.stages, c.access, old));
            }
            *st = SubState {
                layout,
                write_stages: c.stages,
                write_access: if c.writes { c.access } else { vk::AccessFlags2::NONE },
                read_stages: if c.writes { vk::PipelineStageFlags2::NONE } else { c.stages },
                visible_stages: if c.writes { vk::PipelineStageFlags2::NONE } else { c.stages },
                visible_access: if c.writes { vk::AccessFlags2::NONE } else { c.access },
                initialized: st.initialized || c.writes,
            };
        } else {
            let covered = st.visible_stages.contains(c.stages) && st.visible_access.contains(c.access);
            if !st.write_stages.is_empty() && !covered {
                // Widen to everything already visible, so the cross product
                // stages × accesses is covered by this one barrier.
                let dst_stages = st.visible_stages | c.stages;
                let dst_access = st.visible_access | c.access;
                out.push(barrier(st.write_stages, st.write_access, dst_stages, dst_access, st.layout));
                st.visible_stages = dst_stages;
                st.visible_access = dst_access;
            }
            st.read_stages |= c.stages;
        }
    }
    merge(out)
}

/// Joins barriers on consecutive mips of one resource with equal parameters.
fn merge(barriers: Vec<Barrier>) -> Vec<Barrier> {
    let mut out: Vec<Barrier> = Vec::with_capacity(barriers.len());
    for b in barriers {
        if let Some(last) = out.last_mut() {
            let same = last.resource == b.resource
                && last.mips.end == b.mips.start
                && (
                    last.src_stages,
                    last.src_access,
                    last.dst_stages,
                    last.dst_access,
                    last.old_layout,
                    last.new_layout,
                ) == (b.src_stages, b.src_access, b.dst_stages, b.dst_access, b.old_layout, b.new_layout);
            if same {
                last.mips.end = b.mips.end;
                continue;
            }
        }
        out.push(b);
    }
    out
}
