//! `dirocc view`'s flags: `dirocc render`'s own (flattened, so the scene,
//! environment, camera, method and trace flags are defined once) and the
//! viewer's few.

use crate::app::{RenderArgs, DEFAULT_OUT};
use crate::error::{Error, Result};
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args, Debug, Clone)]
pub struct ViewArgs {
    /// Render flags; --width/--height give the window's initial inner size
    /// (the swapchain's size is the render size), --frames counts the
    /// frames of a --screenshot run.
    #[command(flatten)]
    pub render: RenderArgs,
    /// Render --frames frames, presenting each, write the last one and exit.
    /// .png: the presented image, copied back from the swapchain image
    /// before its present; .exr: the linear HDR frame it was tonemapped from.
    #[arg(long, value_name = "PATH")]
    pub screenshot: Option<PathBuf>,
    /// Test hook: after frame F, ask the window for an inner size of WxH.
    /// Frames from then on count toward --frames once the swapchain has
    /// that size.
    #[arg(long, value_name = "F:WxH", value_parser = parse_resize, hide = true)]
    pub resize_at: Option<Resize>,
    /// Test hook: after frame F, act as if these keys were pressed, in
    /// order (letters of M, N, T, V, E, H; `_` for Tab). Repeatable.
    #[arg(long, value_name = "F:KEYS", value_parser = parse_keys, hide = true)]
    pub keys_at: Vec<Keys>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Keys {
    pub after_frame: u32,
    pub keys: Vec<winit::keyboard::KeyCode>,
}

fn parse_keys(s: &str) -> std::result::Result<Keys, String> {
    use winit::keyboard::KeyCode;
    let (f, keys) = s.split_once(':').ok_or_else(|| format!("{s:?}: expected F:KEYS, e.g. 1:TVM"))?;
    let after_frame = f.trim().parse::<u32>().map_err(|e| format!("{f:?}: {e}"))?;
    let keys = keys
        .chars()
        .map(|c| match c.to_ascii_uppercase() {
            'M' => Ok(KeyCode::KeyM),
            'N' => Ok(KeyCode::KeyN),
            'T' => Ok(KeyCode::KeyT),
            'V' => Ok(KeyCode::KeyV),
            'E' => Ok(KeyCode::KeyE),
            'H' => Ok(KeyCode::KeyH),
            '_' => Ok(KeyCode::Tab),
            other => Err(format!("{other:?}: not one of M, N, T, V, E, H, _ (Tab)")),
        })
        .collect::<std::result::Result<Vec<_>, _>>()?;
    Ok(Keys { after_frame, keys })
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Resize {
    pub after_frame: u32,
    pub size: [u32; 2],
}

fn parse_resize(s: &str) -> std::result::Result<Resize, String> {
    let err = || format!("{s:?}: expected F:WxH, e.g. 2:64x48");
    let (f, size) = s.split_once(':').ok_or_else(err)?;
    let (w, h) = size.split_once('x').ok_or_else(err)?;
    let [after_frame, w, h] = [f, w, h].map(|v| v.trim().parse::<u32>());
    match (after_frame, w, h) {
        (Ok(f), Ok(w), Ok(h)) if w > 0 && h > 0 => Ok(Resize { after_frame: f, size: [w, h] }),
        _ => Err(err()),
    }
}

impl ViewArgs {
    /// Refuses the render flags a viewer has no use for (they would be
    /// silently ignored) and checks the screenshot path up front.
    pub fn check(&self) -> Result<()> {
        let r = &self.render;
        let unused = [
            ("--profile", r.profile.is_some()),
            ("--trace", r.trace.is_some()),
            ("--warmup", r.warmup != 0),
            ("--out", r.out != Path::new(DEFAULT_OUT)),
        ];
        if let Some((flag, _)) = unused.iter().find(|(_, given)| *given) {
            return Err(Error::Invalid(format!(
                "{flag} is a `dirocc render` flag: the viewer shows its timings in the window title and on stdout, \
                 and writes an image only with --screenshot PATH"
            )));
        }
        if let Some(path) = &self.screenshot {
            crate::app::output::ImageFormat::from_path(path)?;
            crate::app::output::check_outputs(&[("--screenshot", path.as_path())])?;
        }
        r.check()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    /// `ViewArgs` parsed as `dirocc view` parses them (flattened, as the
    /// command flattens them; the command layer above is not imported).
    fn parse(args: &[&str]) -> std::result::Result<ViewArgs, clap::Error> {
        #[derive(Parser)]
        struct View {
            #[command(flatten)]
            args: ViewArgs,
        }
        let argv = ["dirocc view"].iter().chain(args).copied();
        Ok(View::try_parse_from(argv)?.args)
    }

    #[test]
    fn view_takes_the_render_flags_and_its_own() {
        let a = parse(&["--width", "96", "--height", "64", "--method", "ao", "--trace-scale", "0.25", "--frames", "3"])
            .unwrap();
        assert_eq!((a.render.width, a.render.height, a.render.frames), (96, 64, 3));
        assert_eq!(a.render.core.method, crate::occlusion::Method::Ao);
        assert!(a.screenshot.is_none() && a.resize_at.is_none());
        let a = parse(&["--screenshot", "/tmp/x.png", "--resize-at", "2:64x48"]).unwrap();
        assert_eq!(a.resize_at, Some(Resize { after_frame: 2, size: [64, 48] }));
        assert!(parse(&["--resize-at", "2:0x48"]).is_err());
        assert!(parse(&["--resize-at", "64x48"]).is_err());
        let a = parse(&["--keys-at", "1:tv", "--keys-at", "3:M_"]).unwrap();
        use winit::keyboard::KeyCode;
        assert_eq!(a.keys_at[0], Keys { after_frame: 1, keys: vec![KeyCode::KeyT, KeyCode::KeyV] });
        assert_eq!(a.keys_at[1].keys, [KeyCode::KeyM, KeyCode::Tab]);
        assert!(parse(&["--keys-at", "1:X"]).is_err());
    }

    #[test]
    fn render_only_flags_are_refused_with_the_reason() {
        let a = parse(&["--profile", "/tmp/p.json"]).unwrap();
        let e = a.check().unwrap_err().to_string();
        assert!(e.contains("--profile") && e.contains("--screenshot"), "{e}");
        let a = parse(&["--screenshot", "/tmp/x.jpg"]).unwrap();
        assert!(a.check().is_err());
    }
}
