//! Application support (feature `cli`): what the commands share, below
//! them and above the host renderer. The arguments and their parsers, what
//! a command loads, the outputs it stages, the sector-map cache, the
//! reference at a render's G-buffer, and the Chrome trace. Nothing here
//! imports `crate::commands` (tests/layers.rs).

mod args;
mod loaded;
pub mod output;
pub mod reference_io;
mod run_record;
pub mod sector_cache;
mod sector_maps;
pub mod trace;

pub use args::{flag_name, parse_max_lights, parse_resolution, parse_size, DeviceArgs, RenderArgs, DEFAULT_OUT};
pub use loaded::Loaded;
pub use run_record::profile_settings;
pub use sector_maps::{load_cached_maps, store_cached_maps};

use crate::error::{Error, Result};

/// Writes `text` to stdout. A reader that has gone away (`dirocc graph --dot
/// | head -1`) ends the output quietly; `print!` would panic.
pub fn print_stdout(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Error::file("stdout", e)),
        _ => Ok(()),
    }
}
