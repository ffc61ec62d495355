//! Graphviz view of a compiled frame: passes as boxes (culled ones dashed,
//! with their reason), resources as ellipses, barrier counts on the passes.

use super::compile::{Compiled, Culled};
use super::desc::GraphDesc;
use std::fmt::Write;

pub fn to_dot(desc: &GraphDesc, compiled: &Compiled, skipped: &[Culled]) -> String {
    let mut s = String::from("digraph frame {\n  rankdir=LR;\n  node [fontname=\"Helvetica\"];\n");
    for (i, r) in desc.resources.iter().enumerate() {
        let style = if r.imported { "filled" } else { "solid" };
        let _ = writeln!(s, "  r{i} [shape=ellipse, style={style}, fillcolor=\"#eeeeee\", label=\"{}\"];", r.name);
    }
    for (order, cp) in compiled.passes.iter().enumerate() {
        let p = &desc.passes[cp.index];
        let barriers: usize = cp.step_barriers.iter().map(Vec::len).sum();
        let _ = writeln!(
            s,
            "  p{} [shape=box, style=bold, label=\"{}. {}\\n{:?}, {} step(s), {} barrier(s)\"];",
            cp.index,
            order,
            p.name,
            p.queue,
            p.steps.len(),
            barriers
        );
        let mut seen = Vec::new();
        for u in p.steps.iter().flat_map(|st| &st.uses) {
            let key = (u.resource, u.access.writes());
            if seen.contains(&key) {
                continue;
            }
            seen.push(key);
            let label = format!("{:?}", u.access);
            if u.access.writes() {
                let _ = writeln!(s, "  p{} -> r{} [label=\"{label}\"];", cp.index, u.resource.0);
            } else {
                let _ = writeln!(s, "  r{} -> p{} [label=\"{label}\"];", u.resource.0, cp.index);
            }
        }
    }
    for (i, c) in compiled.culled.iter().chain(skipped).enumerate() {
        let _ = writeln!(
            s,
            "  c{i} [shape=box, style=dashed, color=gray, fontcolor=gray, label=\"{} (culled)\\n{}\"];",
            c.name,
            c.reason.replace('"', "'")
        );
    }
    s.push_str("}\n");
    s
}
