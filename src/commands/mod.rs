//! The command line (feature `cli`): `dirocc render|view|info|voxelize|
//! prefilter|reference|decompose|sweep|profile-diff|selftest|graph`, one
//! module per subcommand (`sweep` is `accuracy::sweep`, `view` is
//! `viewer`: the study and the window are modules of their own). With no
//! arguments, renders the embedded default scene under the default HDRI
//! to `out/default.png`. The top layer: nothing imports it.

pub mod decompose;
mod graph;
mod info;
pub mod prefilter;
pub mod profile_diff;
pub mod reference;
pub mod render;
mod selftest;
pub mod voxelize;

use crate::app::{print_stdout, DeviceArgs, RenderArgs};
use crate::error::Result;
use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(name = "dirocc", version, about = "Directional occlusion via multi-irradiance mapping (Vulkan)")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene (the default when no subcommand is given).
    Render(RenderArgs),
    /// Print the Vulkan devices, the chosen one's driver, limits and the
    /// optional features later passes use.
    Info(DeviceArgs),
    /// Voxelize a scene and write level 0 as a NumPy uint8 array `[z][y][x]`
    /// (1 = occupied) with a JSON sidecar `{origin, voxel_size, resolution}`.
    Voxelize(voxelize::VoxelizeArgs),
    /// Prefilter an environment into N multi-irradiance maps and write them,
    /// with the cone and sector tables, as a NumPy .npz.
    Prefilter(prefilter::PrefilterArgs),
    /// Ray-traced ground truth (E/π with exact visibility) at the G-buffer
    /// a `render` with the same flags shades; EXR plus per-pixel standard error.
    Reference(reference::ReferenceArgs),
    /// The error of a multi frame split by stage (lighting, sectors, cones,
    /// voxels, tracing, upsample) against the ray-traced reference.
    Decompose(decompose::DecomposeArgs),
    /// Scenes × environments × methods × settings: GPU time and error
    /// against cached references, as CSV, JSON, plots and a markdown report.
    Sweep(crate::accuracy::sweep::SweepArgs),
    /// Per-pass median ratios of profiles against the first (B/A), with
    /// the passes only one has and the settings and provenance that differ.
    ProfileDiff(profile_diff::ProfileDiffArgs),
    /// Run the hard-case suite (docs/hard_cases.md: the voxelizer, the
    /// tangent frame, the prefilters, the tracer, the upsample and the
    /// lights at their hardest inputs, each against an analytic value or
    /// its CPU twin) and print the table; exits 1 if any case fails.
    Selftest(selftest::SelftestArgs),
    /// Show the scene in a window, with orbit and fly cameras and keys
    /// that switch method, N, trace scale, debug view and environment
    /// (docs/viewer.md); `--screenshot PATH` writes the last presented frame.
    View(crate::viewer::ViewArgs),
    /// Print the compiled frame graph.
    Graph {
        /// Graphviz DOT on stdout (`dirocc graph --dot | dot -Tsvg > graph.svg`).
        #[arg(long)]
        dot: bool,
        #[command(flatten)]
        render: RenderArgs,
    },
}

pub fn run(cli: Cli) -> Result<()> {
    match cli.command.unwrap_or_else(|| Command::Render(RenderArgs::default())) {
        Command::Render(mut args) => {
            args.default_cache = true;
            render::render(&args).map(|_| ())
        }
        Command::View(mut args) => {
            args.render.default_cache = true;
            crate::viewer::run(&args)
        }
        Command::Info(args) => info::run(&args),
        Command::Voxelize(args) => voxelize::run(&args),
        Command::Prefilter(args) => prefilter::run(&args),
        Command::Reference(args) => reference::run(&args),
        Command::Decompose(args) => decompose::run(&args),
        Command::Sweep(args) => crate::accuracy::sweep::run(&args),
        Command::ProfileDiff(args) => print_stdout(&profile_diff::run(&args)?),
        Command::Selftest(args) => selftest::run(&args),
        Command::Graph { dot, render } => graph::run(dot, &render),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn render_args(args: &[&str]) -> std::result::Result<RenderArgs, clap::Error> {
        let argv = ["dirocc", "render"].iter().chain(args).copied();
        match Cli::try_parse_from(argv)?.command {
            Some(Command::Render(a)) => Ok(a),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn vector_flags_take_negative_components() {
        let a = render_args(&["--eye", "-1,-2,-3e-1", "--target", "-0.3,0.5,-0.5", "--up", "-0,-1,0"]).unwrap();
        assert_eq!(a.eye, Some(Vec3::new(-1.0, -2.0, -0.3)));
        assert_eq!(a.target, Some(Vec3::new(-0.3, 0.5, -0.5)));
        assert_eq!(a.up, Some(Vec3::new(-0.0, -1.0, 0.0)));
        // The flags after a vector are still flags.
        let a = render_args(&["--target", "-1,0,0", "--width", "64"]).unwrap();
        assert_eq!((a.target, a.width), (Some(Vec3::new(-1.0, 0.0, 0.0)), 64));
        // A flag where the vector should be is taken as the value, and refused.
        let err = render_args(&["--eye", "--validate"]).unwrap_err().to_string();
        assert!(err.contains("--eye") && err.contains("\"--validate\""), "{err}");
        let err = render_args(&["--up", "-x,0,0"]).unwrap_err().to_string();
        assert!(err.contains("--up") && err.contains("\"-x\""), "{err}");
    }
}
