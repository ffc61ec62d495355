//! Frame-graph compilation on synthetic graphs: barriers, layouts, culling,
//! validation. Plain data, no GPU.

use ash::vk;
use dirocc::graph::{
    compile, Access, GraphDesc, GraphError, PassDecl, Queue, ResourceDecl, ResourceId, ResourceKind, Stage, StepDecl,
    SubState, Use,
};
use vk::AccessFlags2 as A;
use vk::ImageLayout as L;
use vk::PipelineStageFlags2 as S;

fn image(name: &str, mips: u32, imported: Option<SubState>, export: bool) -> ResourceDecl {
    ResourceDecl {
        name: name.into(),
        kind: ResourceKind::Image { format: vk::Format::R8_UNORM, extent: [16, 16, 16], mip_levels: mips },
        imported: imported.is_some(),
        initial: vec![imported.unwrap_or(SubState::UNDEFINED); mips as usize],
        export,
        host_readback: false,
    }
}

fn buffer(name: &str, export: bool) -> ResourceDecl {
    ResourceDecl {
        name: name.into(),
        kind: ResourceKind::Buffer { size: 64 },
        imported: false,
        initial: vec![SubState::UNDEFINED],
        export,
        host_readback: false,
    }
}

fn u(r: usize, access: Access) -> Use {
    Use { resource: ResourceId(r), access, mips: 0..1 }
}

fn um(r: usize, access: Access, mips: std::ops::Range<u32>) -> Use {
    Use { resource: ResourceId(r), access, mips }
}

fn pass(name: &str, steps: Vec<Vec<Use>>) -> PassDecl {
    PassDecl {
        name: name.into(),
        queue: Queue::Compute,
        steps: steps.into_iter().map(|uses| StepDecl { uses, ..Default::default() }).collect(),
        side_effect: false,
    }
}

const CS: Stage = Stage::Compute;

#[test]
fn write_then_read_gets_one_transition_barrier() {
    let desc = GraphDesc {
        resources: vec![image("a", 1, None, false), image("b", 1, None, true)],
        passes: vec![
            pass("produce", vec![vec![u(0, Access::StorageWrite(CS))]]),
            pass("consume", vec![vec![u(0, Access::Sampled(CS)), u(1, Access::StorageWrite(CS))]]),
        ],
    };
    let c = compile(&desc).unwrap();
    assert_eq!(c.passes.len(), 2);
    // produce: the first use of a transient is a discard transition.
    let first = &c.passes[0].step_barriers[0];
    assert_eq!(first.len(), 1);
    assert_eq!((first[0].old_layout, first[0].new_layout), (L::UNDEFINED, L::GENERAL));
    assert_eq!(first[0].src_stages, S::NONE);
    // consume: a RAW barrier with the layout change for "a", discard for "b".
    let second = &c.passes[1].step_barriers[0];
    let a = second.iter().find(|b| b.resource == ResourceId(0)).unwrap();
    assert_eq!((a.src_stages, a.src_access), (S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE));
    assert_eq!((a.dst_stages, a.dst_access), (S::COMPUTE_SHADER, A::SHADER_SAMPLED_READ));
    assert_eq!((a.old_layout, a.new_layout), (L::GENERAL, L::READ_ONLY_OPTIMAL));
    assert_eq!(second.len(), 2);
    assert_eq!(c.edges, vec![(0, 1, ResourceId(0))]);
}

#[test]
fn read_after_read_needs_no_barrier() {
    let desc = GraphDesc {
        resources: vec![
            image("env", 1, Some(SubState::READY), false),
            image("o1", 1, None, true),
            image("o2", 1, None, true),
        ],
        passes: vec![
            pass("r1", vec![vec![u(0, Access::Sampled(CS)), u(1, Access::StorageWrite(CS))]]),
            pass("r2", vec![vec![u(0, Access::Sampled(CS)), u(2, Access::StorageWrite(CS))]]),
        ],
    };
    let c = compile(&desc).unwrap();
    for p in &c.passes {
        assert!(p.step_barriers[0].iter().all(|b| b.resource != ResourceId(0)), "{:?}", p.step_barriers);
    }
    // And a second read after a barrier-covered read adds none either.
    let desc = GraphDesc {
        resources: vec![image("t", 1, None, false), image("o", 1, None, true)],
        passes: vec![
            pass("w", vec![vec![u(0, Access::StorageWrite(CS))]]),
            pass("r1", vec![vec![u(0, Access::Sampled(CS))]]),
            pass("r2", vec![vec![u(0, Access::Sampled(CS)), u(1, Access::StorageWrite(CS))]]),
        ],
    };
    let mut desc = desc;
    desc.passes[1].side_effect = true;
    let c = compile(&desc).unwrap();
    let on_t = |i: usize| c.passes[i].step_barriers[0].iter().filter(|b| b.resource == ResourceId(0)).count();
    assert_eq!((on_t(0), on_t(1), on_t(2)), (1, 1, 0));
}

#[test]
fn read_in_a_new_stage_widens_visibility() {
    let desc = GraphDesc {
        resources: vec![image("t", 1, None, false), image("o", 1, None, true)],
        passes: vec![
            pass("w", vec![vec![u(0, Access::StorageWrite(CS))]]),
            pass("frag", vec![vec![u(0, Access::StorageRead(Stage::Fragment))]]),
            pass("comp", vec![vec![u(0, Access::StorageRead(CS)), u(1, Access::StorageWrite(CS))]]),
        ],
    };
    let mut desc = desc;
    desc.passes[1].side_effect = true;
    let c = compile(&desc).unwrap();
    let b = c.passes[2].step_barriers[0].iter().find(|b| b.resource == ResourceId(0)).unwrap();
    assert!(b.dst_stages.contains(S::COMPUTE_SHADER | S::FRAGMENT_SHADER));
    assert_eq!(b.src_access, A::SHADER_STORAGE_WRITE);
    assert_eq!(b.old_layout, b.new_layout);
}

#[test]
fn write_after_read_is_an_execution_dependency() {
    let desc = GraphDesc {
        resources: vec![image("t", 1, None, true), buffer("seed", false)],
        passes: vec![
            pass("w1", vec![vec![u(0, Access::StorageWrite(CS))]]),
            pass("read", vec![vec![u(0, Access::Sampled(CS)), u(1, Access::StorageWrite(CS))]]),
            pass("w2", vec![vec![u(0, Access::StorageReadWrite(CS))]]),
        ],
    };
    let mut desc = desc;
    desc.passes[1].side_effect = true;
    let c = compile(&desc).unwrap();
    let b = &c.passes[2].step_barriers[0][0];
    assert_eq!((b.old_layout, b.new_layout), (L::READ_ONLY_OPTIMAL, L::GENERAL));
    assert!(b.src_stages.contains(S::COMPUTE_SHADER));
    assert_eq!(b.dst_access, A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE);
}

#[test]
fn mip_chain_gets_per_level_barriers() {
    // voxel_mips-like: step k reads level k and writes level k+1.
    let levels = 5;
    let steps: Vec<Vec<Use>> = (0..levels - 1)
        .map(|k| vec![um(0, Access::StorageRead(CS), k..k + 1), um(0, Access::StorageWrite(CS), k + 1..k + 2)])
        .collect();
    let desc = GraphDesc {
        resources: vec![image("voxels", levels, None, true)],
        passes: vec![pass("clear", vec![vec![um(0, Access::TransferWrite, 0..1)]]), pass("mips", steps)],
    };
    let c = compile(&desc).unwrap();
    let mips = &c.passes[1];
    assert_eq!(mips.step_barriers.len(), 4);
    for (k, barriers) in mips.step_barriers.iter().enumerate() {
        let k = k as u32;
        let read = barriers.iter().find(|b| b.mips == (k..k + 1)).expect("barrier on the level read");
        let write = barriers.iter().find(|b| b.mips == (k + 1..k + 2)).expect("barrier on the level written");
        assert_eq!(barriers.len(), 2, "step {k}: {barriers:?}");
        if k == 0 {
            assert_eq!((read.src_stages, read.src_access), (S::ALL_TRANSFER, A::TRANSFER_WRITE));
            assert_eq!(read.old_layout, L::TRANSFER_DST_OPTIMAL);
        } else {
            assert_eq!((read.src_stages, read.src_access), (S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE));
            assert_eq!(read.old_layout, L::GENERAL);
        }
        assert_eq!(read.dst_access, A::SHADER_STORAGE_READ);
        assert_eq!((write.old_layout, write.new_layout), (L::UNDEFINED, L::GENERAL));
    }
    // Reading all levels afterwards: one merged barrier only for levels whose
    // last write is not yet visible (levels 1..5; level 0 was read already,
    // but its visibility covers STORAGE_READ, not SAMPLED_READ).
    let mut desc = desc;
    desc.resources.push(image("out", 1, None, true));
    desc.passes.push(pass("trace", vec![vec![um(0, Access::Sampled(CS), 0..levels), u(1, Access::StorageWrite(CS))]]));
    let c = compile(&desc).unwrap();
    let last = &c.passes[2].step_barriers[0];
    let on_vox: Vec<_> = last.iter().filter(|b| b.resource == ResourceId(0)).collect();
    let covered: u32 = on_vox.iter().map(|b| b.mips.end - b.mips.start).sum();
    assert_eq!(covered, levels);
    assert!(on_vox.len() <= 2, "levels merge into ranges: {on_vox:?}");
}

#[test]
fn passes_reaching_no_sink_are_culled_with_reason() {
    let desc = GraphDesc {
        resources: vec![image("used", 1, None, false), image("unused", 1, None, false), image("out", 1, None, true)],
        passes: vec![
            pass("a", vec![vec![u(0, Access::StorageWrite(CS))]]),
            pass("dead", vec![vec![u(0, Access::Sampled(CS)), u(1, Access::StorageWrite(CS))]]),
            pass("b", vec![vec![u(0, Access::Sampled(CS)), u(2, Access::StorageWrite(CS))]]),
        ],
    };
    let c = compile(&desc).unwrap();
    let kept: Vec<usize> = c.passes.iter().map(|p| p.index).collect();
    assert_eq!(kept, vec![0, 2]);
    assert_eq!(c.culled.len(), 1);
    assert_eq!(c.culled[0].name, "dead");
    assert!(c.culled[0].reason.contains("unused"), "{}", c.culled[0].reason);
    // A write that is overwritten before anyone reads it is dead too.
    let desc = GraphDesc {
        resources: vec![image("x", 1, None, true)],
        passes: vec![
            pass("first", vec![vec![u(0, Access::StorageWrite(CS))]]),
            pass("second", vec![vec![u(0, Access::StorageWrite(CS))]]),
        ],
    };
    let c = compile(&desc).unwrap();
    assert_eq!(c.passes.iter().map(|p| p.index).collect::<Vec<_>>(), vec![1]);
    // Side effects are kept regardless.
    let mut desc = desc;
    desc.passes[0].side_effect = true;
    assert_eq!(compile(&desc).unwrap().passes.len(), 2);
}

#[test]
fn a_pass_reads_its_own_earlier_output() {
    // Within one pass: step 1 reads what step 0 wrote.
    let desc = GraphDesc {
        resources: vec![image("acc", 1, None, true)],
        passes: vec![pass(
            "accumulate",
            vec![vec![u(0, Access::StorageWrite(CS))], vec![u(0, Access::StorageReadWrite(CS))]],
        )],
    };
    let c = compile(&desc).unwrap();
    let b = &c.passes[0].step_barriers[1];
    assert_eq!(b.len(), 1);
    assert_eq!(
        (b[0].src_access, b[0].dst_access),
        (A::SHADER_STORAGE_WRITE, A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE)
    );
    // Across frames: the state the frame leaves is the next frame's start.
    let mut history = image("history", 1, Some(SubState::UNDEFINED), true);
    let frame = |history: ResourceDecl| GraphDesc {
        resources: vec![history],
        passes: vec![pass("temporal", vec![vec![u(0, Access::StorageReadWrite(CS))]])],
    };
    // Frame 0 cannot read history that was never written...
    assert!(matches!(compile(&frame(history.clone())), Err(GraphError::ReadBeforeWrite { .. })));
    // ...so it writes it first; frame 1 then reads it back with a barrier from frame 0's write.
    let first = GraphDesc {
        resources: vec![history.clone()],
        passes: vec![pass("temporal", vec![vec![u(0, Access::StorageWrite(CS))]])],
    };
    let c0 = compile(&first).unwrap();
    history.initial = c0.final_states[0].clone();
    let c1 = compile(&frame(history)).unwrap();
    let b = &c1.passes[0].step_barriers[0][0];
    assert_eq!((b.src_stages, b.src_access), (S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE));
    assert_eq!((b.old_layout, b.new_layout), (L::GENERAL, L::GENERAL));
}

#[test]
fn buffers_have_no_layouts_and_first_writes_need_no_barrier() {
    let desc = GraphDesc {
        resources: vec![buffer("b", false), image("o", 1, None, true)],
        passes: vec![
            pass("fill", vec![vec![u(0, Access::TransferWrite)]]),
            pass("use", vec![vec![u(0, Access::StorageRead(CS)), u(1, Access::StorageWrite(CS))]]),
        ],
    };
    let c = compile(&desc).unwrap();
    assert!(c.passes[0].step_barriers[0].is_empty());
    let b = c.passes[1].step_barriers[0].iter().find(|b| b.resource == ResourceId(0)).unwrap();
    assert_eq!((b.old_layout, b.new_layout), (L::UNDEFINED, L::UNDEFINED));
    assert_eq!((b.src_access, b.dst_access), (A::TRANSFER_WRITE, A::SHADER_STORAGE_READ));
}

#[test]
fn host_readback_gets_a_final_host_barrier() {
    let mut b = buffer("readback", false);
    b.host_readback = true;
    let desc = GraphDesc { resources: vec![b], passes: vec![pass("copy", vec![vec![u(0, Access::TransferWrite)]])] };
    let c = compile(&desc).unwrap();
    assert_eq!(c.passes.len(), 1);
    assert_eq!(c.final_barriers.len(), 1);
    assert_eq!((c.final_barriers[0].dst_stages, c.final_barriers[0].dst_access), (S::HOST, A::HOST_READ));
}

#[test]
fn invalid_graphs_are_rejected() {
    let read_unwritten = GraphDesc {
        resources: vec![image("never", 1, None, false), image("o", 1, None, true)],
        passes: vec![pass("p", vec![vec![u(0, Access::Sampled(CS)), u(1, Access::StorageWrite(CS))]])],
    };
    assert!(
        matches!(compile(&read_unwritten), Err(GraphError::ReadBeforeWrite { ref resource, .. }) if resource == "never")
    );

    let conflict = GraphDesc {
        resources: vec![image("x", 1, None, true)],
        passes: vec![pass("p", vec![vec![u(0, Access::StorageWrite(CS)), u(0, Access::ColorAttachment)]])],
    };
    assert!(matches!(compile(&conflict), Err(GraphError::Conflict { .. })));

    let layout_clash = GraphDesc {
        resources: vec![image("x", 1, Some(SubState::READY), false), image("o", 1, None, true)],
        passes: vec![pass(
            "p",
            vec![vec![u(0, Access::Sampled(CS)), u(0, Access::StorageRead(CS)), u(1, Access::StorageWrite(CS))]],
        )],
    };
    assert!(matches!(compile(&layout_clash), Err(GraphError::Conflict { .. })));

    let distinct_mips_ok = GraphDesc {
        resources: vec![image("x", 2, None, true)],
        passes: vec![
            pass("a", vec![vec![um(0, Access::StorageWrite(CS), 0..1)]]),
            pass("b", vec![vec![um(0, Access::Sampled(CS), 0..1), um(0, Access::StorageWrite(CS), 1..2)]]),
        ],
    };
    assert!(compile(&distinct_mips_ok).is_ok());

    let out_of_range = GraphDesc {
        resources: vec![image("x", 2, None, true)],
        passes: vec![pass("p", vec![vec![um(0, Access::StorageWrite(CS), 1..3)]])],
    };
    assert!(matches!(compile(&out_of_range), Err(GraphError::OutOfRange { .. })));

    let duplicate = GraphDesc {
        resources: vec![image("x", 1, None, true)],
        passes: vec![
            pass("p", vec![vec![u(0, Access::StorageWrite(CS))]]),
            pass("p", vec![vec![u(0, Access::StorageWrite(CS))]]),
        ],
    };
    assert!(matches!(compile(&duplicate), Err(GraphError::DuplicatePass(_))));

    let unknown = GraphDesc { resources: vec![], passes: vec![pass("p", vec![vec![u(7, Access::StorageWrite(CS))]])] };
    assert!(matches!(compile(&unknown), Err(GraphError::UnknownResource { id: 7, .. })));
}
