//! `dirocc view`: the renderer in a window (docs/viewer.md). The frame is
//! `dirocc render`'s — the same `Renderer`, settings and camera defaults —
//! ending in a blit into a swapchain image (`renderer/present.rs`); keys
//! switch method, N, trace scale, debug view and environment without a
//! restart, each paying only for what it changes (`session.rs`).

mod app;
mod args;
pub mod camera;
mod input;
mod modes;
mod session;
mod timing;

pub use args::{Resize, ViewArgs};

use crate::error::{Error, Result};
use winit::event_loop::EventLoop;

pub const HELP: &str = "\
keys (dirocc view):
  mouse       orbit camera: left-drag orbits the target, wheel zooms, right/middle-drag pans
              fly camera:   drag looks around, wheel steps forward
  W A S D     fly: forward, left, back, right; Q / E down / up; Shift faster
  Tab         switch the orbit and fly cameras
  M           method: none, ao, bent-normal, multi (a new occlusion core)
  N           sector count N, the divisors of --cones (multi: a new occlusion core)
  T           trace scale 1, 0.5, 0.25 (per frame)
  V           debug view: none, ao, bent-normal, lights, voxels, sector:0 (per frame among the
              visibility views of a tracing method; voxels, or a view under none, a new core)
  E           environment: the next .exr of assets/env (orbit camera; prefilters only)
  P           hold / play the scene's animations and --animate motions
  H           this help
  Esc         quit";

/// Prints a line on stdout; a reader that went away is not an error.
fn say(text: impl std::fmt::Display) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{text}");
}

pub fn run(args: &ViewArgs) -> Result<()> {
    args.check()?;
    let display = std::env::var_os("DISPLAY").filter(|d| !d.is_empty());
    let Some(display) = display else {
        return Err(Error::Invalid(format!("DISPLAY is not set: the viewer needs an X server ({HEADLESS})")));
    };
    let event_loop = EventLoop::new().map_err(|e| no_display(&display.to_string_lossy(), &e.to_string()))?;
    let mut app = app::App::new(args.clone());
    event_loop.run_app(&mut app).map_err(|e| Error::Invalid(format!("window event loop: {e}")))?;
    app.result
}

/// The error for a window system that would not start on `display`:
/// winit's own text (`e`) leads with its source location ("os error at
/// …/winit-0.30.13/src/platform_impl/linux/mod.rs:788: Failed to open
/// connection to X server"), which says nothing to a user; keep its reason.
fn no_display(display: &str, e: &str) -> Error {
    let reason = e.strip_prefix("os error at ").and_then(|rest| rest.split_once(": ").map(|(_, r)| r)).unwrap_or(e);
    Error::Invalid(format!(
        "cannot open the X display DISPLAY={display:?} ({reason}): the viewer needs an X server running there; \
         {HEADLESS}"
    ))
}

/// What a machine without a display can do instead.
const HEADLESS: &str = "headless, run it under xvfb-run -a, or write images with `dirocc render`";

#[cfg(test)]
mod display_tests {
    #[test]
    fn a_display_that_cannot_be_opened_is_named_without_winits_source_path() {
        let e = "os error at /root/.cargo/registry/src/x/winit-0.30.13/src/platform_impl/linux/mod.rs:788: \
                 Failed to open connection to X server";
        let msg = super::no_display(":7", e).to_string();
        assert!(msg.contains("DISPLAY=\":7\"") && msg.contains("Failed to open connection to X server"), "{msg}");
        assert!(msg.contains("xvfb-run") && msg.contains("dirocc render") && !msg.contains("winit"), "{msg}");
        assert!(super::no_display(":7", "other").to_string().contains("(other)"));
    }
}
