//! Accuracy: the renderer's error against the ray-traced reference — split
//! by stage (`decompose`) and across settings (`sweep`).

pub mod axes;
pub mod cache;
pub mod decompose;
pub mod figures;
pub mod metrics;
pub mod report;
pub mod shard;
pub mod sweep;
