//! The window and its event loop (winit's `ApplicationHandler`): input to
//! the controls and the session, one frame per redraw, the title and the
//! once-a-second timing report, and the `--screenshot` run's end.

use super::args::ViewArgs;
use super::input::{Controls, Mode};
use super::session::{Frame, Session};
use super::{say, HELP};
use crate::app::Loaded;
use crate::error::{Error, Result};
use crate::gpu::{Context, Gpu, Swapchain, WindowHandles};
use crate::renderer::FRAMES_IN_FLIGHT;
use raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, KeyEvent, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

/// How long a `--resize-at` waits for the window to take its new size
/// before giving up (a window manager may refuse it): a guard against
/// hanging, not a measurement.
const RESIZE_PATIENCE: Duration = Duration::from_secs(30);

/// Seconds between the stdout timing reports.
const REPORT_EVERY: Duration = Duration::from_secs(1);

pub struct App {
    args: ViewArgs,
    // Field order is drop order: the session (its surface) before the window.
    session: Option<Session>,
    controls: Option<Controls>,
    window: Option<Window>,
    /// The run's outcome; an error ends the loop.
    pub result: Result<()>,
    /// No swapchain while the window has no area: wait for a resize.
    paused: bool,
    /// The screenshot is written: no more frames while the loop winds down.
    done: bool,
    /// Presented frames that count toward `--frames`.
    counted: u32,
    /// A size `--resize-at` asked for that the swapchain does not have yet.
    awaiting: Option<([u32; 2], Instant)>,
    last_frame: Instant,
    last_report: Instant,
    /// Scene time of the animations and --animate motions (seconds).
    scene_time: f32,
    /// P holds the motion.
    motion_held: bool,
}

impl App {
    pub fn new(args: ViewArgs) -> App {
        let now = Instant::now();
        App {
            args,
            session: None,
            controls: None,
            window: None,
            result: Ok(()),
            paused: false,
            done: false,
            counted: 0,
            awaiting: None,
            last_frame: now,
            last_report: now,
            scene_time: 0.0,
            motion_held: false,
        }
    }

    /// Opens the window, then the device on it, the scene and the renderer.
    fn start(&mut self, el: &ActiveEventLoop) -> Result<()> {
        let r = &self.args.render;
        let attrs = Window::default_attributes()
            .with_title("dirocc view")
            .with_inner_size(PhysicalSize::new(r.width, r.height));
        let window = el.create_window(attrs).map_err(|e| Error::Invalid(format!("cannot open a window: {e}")))?;
        let handle_err = |e: raw_window_handle::HandleError| Error::Invalid(format!("window handle: {e}"));
        let handles = WindowHandles {
            display: window.display_handle().map_err(handle_err)?.as_raw(),
            window: window.window_handle().map_err(handle_err)?.as_raw(),
        };
        let mut surface = None;
        let loaded = Loaded::with_gpu(r, |options| {
            let (gpu, s) = Context::for_window(options, handles)?;
            surface = Some(s);
            Ok(gpu)
        })?;
        let surface = surface.ok_or_else(|| Error::Invalid("the device was opened without a surface".into()))?;
        let swapchain = Swapchain::new(&loaded.gpu, surface, FRAMES_IN_FLIGHT)?;
        let renderer = loaded.renderer(r)?;
        let b = loaded.scene.bounds();
        let size = if b.is_empty() { 2.0 } else { (b.max - b.min).length() };
        self.controls = Some(Controls::new(renderer.settings.camera, size));
        say(format!(
            "viewing {} ({} triangles) under {} on {}",
            loaded.scene_name,
            renderer.triangles(),
            loaded.env.name,
            loaded.gpu.info.name
        ));
        let env = r.env_path();
        self.session = Some(Session::new(loaded, &env, swapchain, renderer, r.sector_cache())?);
        self.window = Some(window);
        say(HELP);
        Ok(())
    }

    fn fail(&mut self, el: &ActiveEventLoop, e: Error) {
        if self.result.is_ok() {
            self.result = Err(e);
        }
        el.exit();
    }

    /// Everything that changes with time before a frame is recorded, `dt`
    /// seconds after the last one: the fly
    /// camera's key-driven moves. A scene animated over time is posed
    /// here too, before the frame that shows it.
    fn advance(&mut self, dt: f32) -> Result<()> {
        if let Some(c) = &mut self.controls {
            c.update(dt);
        }
        let Some(session) = &mut self.session else { return Ok(()) };
        // A --screenshot run steps the scene by --time-step per presented
        // frame, as `dirocc render --frames` does, so the two agree; a live
        // window follows the clock and loops the motion's cycle.
        let t = if self.args.screenshot.is_some() {
            self.args.render.time_of(self.counted)
        } else {
            if !self.motion_held {
                self.scene_time += dt;
            }
            let period = session.loaded.motion.period(&session.loaded.scene);
            if period > 0.0 {
                self.scene_time %= period;
            }
            self.scene_time
        };
        session.pose(t)
    }

    fn redraw(&mut self, el: &ActiveEventLoop) -> Result<()> {
        let now = Instant::now();
        let dt = (now - self.last_frame).as_secs_f32();
        self.last_frame = now;
        self.advance(dt)?;
        let (Some(window), Some(session), Some(controls)) = (&self.window, &mut self.session, &self.controls) else {
            return Ok(());
        };
        let inner = window.inner_size();
        let Some(extent) = session.prepare([inner.width, inner.height])? else {
            self.paused = true;
            return Ok(());
        };
        if let Some((size, since)) = self.awaiting {
            if extent == size {
                self.awaiting = None;
            } else if since.elapsed() > RESIZE_PATIENCE {
                return Err(Error::Invalid(format!(
                    "--resize-at: the window did not take the size {}x{} (it is {}x{})",
                    size[0], size[1], extent[0], extent[1]
                )));
            }
        }
        let counts = self.awaiting.is_none();
        let readback = self.args.screenshot.is_some() && counts && self.counted + 1 == self.args.render.frames;
        let images = match session.frame(controls.camera, readback)? {
            Frame::Skipped => return Ok(()),
            Frame::Presented(images) => images,
        };
        window.set_title(&format!(
            "dirocc view: {} ({:?}), {}",
            session.describe(),
            controls.mode,
            session.timings.short()
        ));
        if self.last_report.elapsed() >= REPORT_EVERY && !session.timings.is_empty() {
            self.last_report = Instant::now();
            say(session.timings.report());
        }
        if !counts {
            return Ok(());
        }
        self.counted += 1;
        if let Some(images) = images {
            let path = self.args.screenshot.clone().unwrap_or_default();
            crate::app::output::write_image(&path, &images)?;
            say(format!(
                "wrote {} ({}x{}, frame {} as presented)",
                path.display(),
                images.width,
                images.height,
                self.counted
            ));
            self.done = true;
            el.exit();
            return Ok(());
        }
        let keys: Vec<KeyCode> =
            self.args.keys_at.iter().filter(|k| k.after_frame == self.counted).flat_map(|k| k.keys.clone()).collect();
        for code in keys {
            self.command(el, code)?;
        }
        let (Some(window), Some(session)) = (&self.window, &mut self.session) else { return Ok(()) };
        if let Some(r) = self.args.resize_at.filter(|r| r.after_frame == self.counted) {
            self.args.resize_at = None;
            let [w, h] = r.size;
            // X11 answers later, with a Resized event; where the size is
            // taken at once the swapchain is stale all the same.
            let _ = window.request_inner_size(PhysicalSize::new(w, h));
            session.stale = true;
            self.awaiting = Some((r.size, Instant::now()));
            say(format!("--resize-at: asked the window for {w}x{h} after frame {}", self.counted));
        }
        Ok(())
    }

    fn key(&mut self, el: &ActiveEventLoop, event: KeyEvent) -> Result<()> {
        let PhysicalKey::Code(code) = event.physical_key else { return Ok(()) };
        let Some(controls) = &mut self.controls else { return Ok(()) };
        // Movement keys belong to the fly camera (E is its "up" there); a
        // release always reaches it so that no key stays held.
        let flying = controls.mode == Mode::Fly;
        let movement = (flying || event.state == ElementState::Released) && controls.key(code, event.state);
        if movement && flying {
            return Ok(());
        }
        if event.state != ElementState::Pressed || event.repeat {
            return Ok(());
        }
        self.command(el, code)
    }

    /// What a key other than a movement key does.
    fn command(&mut self, el: &ActiveEventLoop, code: KeyCode) -> Result<()> {
        let (Some(session), Some(controls)) = (&mut self.session, &mut self.controls) else { return Ok(()) };
        match code {
            KeyCode::Tab => {
                let mode = controls.toggle_mode();
                say(format!("Tab: {mode:?} camera"));
            }
            KeyCode::KeyM => session.cycle_method()?,
            KeyCode::KeyN => session.cycle_sectors()?,
            KeyCode::KeyT => session.cycle_trace_scale()?,
            KeyCode::KeyV => session.cycle_view()?,
            KeyCode::KeyE => session.cycle_env()?,
            KeyCode::KeyP => {
                self.motion_held = !self.motion_held;
                say(if self.motion_held { "P: motion held" } else { "P: motion plays" });
            }
            KeyCode::KeyH => say(HELP),
            KeyCode::Escape => el.exit(),
            _ => {}
        }
        Ok(())
    }

    /// Ends the session: the device is idle and every Vulkan object of
    /// the viewer destroyed, then any validation message fails the run.
    fn finish(&mut self) {
        let Some(session) = self.session.take() else { return };
        let gpu: Gpu = session.loaded.gpu.clone();
        drop(session);
        if gpu.validation_enabled {
            let n = gpu.validation_messages();
            say(format!("validation: {n} message(s)"));
            if n > 0 && self.result.is_ok() {
                self.result = Err(Error::Invalid(format!("validation reported {n} message(s)")));
            }
        }
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        if let Err(e) = self.start(el) {
            self.fail(el, e);
        }
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let outcome = match event {
            WindowEvent::CloseRequested => {
                el.exit();
                Ok(())
            }
            WindowEvent::Resized(size) => {
                if let Some(s) = &mut self.session {
                    s.stale = true;
                }
                // Zero-sized (minimized): no swapchain, no frames, until
                // a resize gives the window an area again.
                self.paused = size.width == 0 || size.height == 0;
                Ok(())
            }
            WindowEvent::KeyboardInput { event, .. } => self.key(el, event),
            WindowEvent::ModifiersChanged(m) => {
                if let Some(c) = &mut self.controls {
                    c.set_fast(m.state().shift_key());
                }
                Ok(())
            }
            WindowEvent::MouseInput { state, button, .. } => {
                if let Some(c) = &mut self.controls {
                    c.button(button, state);
                }
                Ok(())
            }
            WindowEvent::CursorMoved { position, .. } => {
                let height = self.window.as_ref().map_or(1, |w| w.inner_size().height);
                if let Some(c) = &mut self.controls {
                    c.cursor(position.x, position.y, height);
                }
                Ok(())
            }
            WindowEvent::MouseWheel { delta, .. } => {
                if let Some(c) = &mut self.controls {
                    c.wheel(delta);
                }
                Ok(())
            }
            WindowEvent::RedrawRequested if !self.paused && !self.done => self.redraw(el),
            _ => Ok(()),
        };
        if let Err(e) = outcome {
            self.fail(el, e);
        }
    }

    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        // Frames run back to back (the timings need them, and the fly camera
        // moves between events); paused, the loop sleeps until an event.
        match (&self.window, self.paused || self.done) {
            (Some(w), false) => {
                w.request_redraw();
                el.set_control_flow(ControlFlow::Poll);
            }
            _ => el.set_control_flow(ControlFlow::Wait),
        }
    }

    fn exiting(&mut self, _el: &ActiveEventLoop) {
        self.finish();
    }
}
