//! `dirocc graph`: the compiled frame graph of a render's settings, as the
//! pass list or (`--dot`) Graphviz DOT.

use crate::app::{print_stdout, Loaded, RenderArgs};
use crate::error::Result;

pub fn run(dot: bool, render: &RenderArgs) -> Result<()> {
    let loaded = Loaded::new(render)?;
    let renderer = loaded.renderer(render)?;
    let text = renderer.dot()?;
    if dot {
        print_stdout(&text)
    } else {
        let boxes: Vec<&str> = text.lines().filter(|l| l.contains("label=\"") && l.contains("shape=box")).collect();
        print_stdout(&(boxes.join("\n") + "\n"))
    }
}
