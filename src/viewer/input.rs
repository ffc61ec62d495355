//! Mouse and keyboard to camera moves. Orbit (the start): left-drag orbits
//! about the target, the wheel zooms, right- or middle-drag pans. Fly:
//! W/A/S/D move, Q/E go down/up, dragging with any button looks around,
//! Shift moves faster. Tab switches; the camera carries over.

use super::camera::{fly, look, orbit, pan, zoom};
use crate::camera::Camera;
use glam::Vec3;
use winit::event::{ElementState, MouseButton, MouseScrollDelta};
use winit::keyboard::KeyCode;

/// Radians per pixel of drag.
const TURN_PER_PIXEL: f32 = 0.005;
/// Distance factor per wheel line.
const ZOOM_PER_LINE: f32 = 0.9;
/// Scene sizes per second in fly mode, and the factor Shift adds.
const FLY_SPEED: f32 = 0.25;
const FAST: f32 = 4.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Orbit,
    Fly,
}

pub struct Controls {
    pub mode: Mode,
    pub camera: Camera,
    /// The bounds' diagonal: what fly speed and the closest zoom scale with.
    scene_size: f32,
    /// Held movement keys: right, up, forward (each −1, 0 or 1 when summed).
    keys: [bool; 6],
    fast: bool,
    left: bool,
    pan_button: bool,
    cursor: Option<(f64, f64)>,
}

impl Controls {
    pub fn new(camera: Camera, scene_size: f32) -> Controls {
        Controls {
            mode: Mode::Orbit,
            camera,
            scene_size: scene_size.max(1e-6),
            keys: [false; 6],
            fast: false,
            left: false,
            pan_button: false,
            cursor: None,
        }
    }

    pub fn toggle_mode(&mut self) -> Mode {
        self.mode = match self.mode {
            Mode::Orbit => Mode::Fly,
            Mode::Fly => Mode::Orbit,
        };
        self.mode
    }

    pub fn set_fast(&mut self, shift: bool) {
        self.fast = shift;
    }

    /// A movement key; returns whether it is one.
    pub fn key(&mut self, code: KeyCode, state: ElementState) -> bool {
        let slot = match code {
            KeyCode::KeyD => 0,
            KeyCode::KeyA => 1,
            KeyCode::KeyE => 2,
            KeyCode::KeyQ => 3,
            KeyCode::KeyW => 4,
            KeyCode::KeyS => 5,
            _ => return false,
        };
        self.keys[slot] = state == ElementState::Pressed;
        true
    }

    pub fn button(&mut self, button: MouseButton, state: ElementState) {
        let down = state == ElementState::Pressed;
        match button {
            MouseButton::Left => self.left = down,
            MouseButton::Right | MouseButton::Middle => self.pan_button = down,
            _ => {}
        }
    }

    /// The cursor moved to `(x, y)` in a window `height` pixels high.
    pub fn cursor(&mut self, x: f64, y: f64, height: u32) {
        let (dx, dy) = match self.cursor.replace((x, y)) {
            Some((px, py)) => ((x - px) as f32, (y - py) as f32),
            None => return,
        };
        let c = &self.camera;
        self.camera = match self.mode {
            // Dragging right turns the scene right (the eye goes left);
            // dragging down shows it from above.
            Mode::Orbit if self.left => orbit(c, -dx * TURN_PER_PIXEL, dy * TURN_PER_PIXEL),
            // The point under the cursor follows it.
            Mode::Orbit if self.pan_button => pan(c, -dx / height.max(1) as f32, dy / height.max(1) as f32),
            Mode::Fly if self.left || self.pan_button => look(c, -dx * TURN_PER_PIXEL, -dy * TURN_PER_PIXEL),
            _ => *c,
        };
    }

    pub fn wheel(&mut self, delta: MouseScrollDelta) {
        let lines = match delta {
            MouseScrollDelta::LineDelta(_, y) => y,
            MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
        };
        if self.mode == Mode::Orbit {
            self.camera = zoom(&self.camera, ZOOM_PER_LINE.powf(lines), self.scene_size);
        } else {
            // Flying, the wheel steps along the view.
            self.camera = fly(&self.camera, Vec3::Z * lines * self.scene_size * 0.05);
        }
    }

    /// Applies the held keys over `dt` seconds (fly mode).
    pub fn update(&mut self, dt: f32) {
        if self.mode != Mode::Fly {
            return;
        }
        let axis = |pos: usize, neg: usize| self.keys[pos] as i32 as f32 - self.keys[neg] as i32 as f32;
        let dir = Vec3::new(axis(0, 1), axis(2, 3), axis(4, 5));
        let speed = FLY_SPEED * self.scene_size * if self.fast { FAST } else { 1.0 };
        self.camera = fly(&self.camera, dir * speed * dt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controls() -> Controls {
        let cam = Camera { eye: Vec3::new(0.0, 1.0, 5.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 45.0 };
        Controls::new(cam, 4.0)
    }

    #[test]
    fn left_drag_orbits_and_right_drag_pans_in_orbit_mode() {
        let mut c = controls();
        let start = c.camera;
        // Moving without a button held changes nothing.
        c.cursor(10.0, 10.0, 64);
        c.cursor(30.0, 10.0, 64);
        assert_eq!(c.camera, start);
        c.button(MouseButton::Left, ElementState::Pressed);
        c.cursor(50.0, 10.0, 64);
        assert_eq!(c.camera.target, start.target);
        // Dragging right moves the eye to the left (−x seen from +z).
        assert!(c.camera.eye.x < -0.1, "{:?}", c.camera.eye);
        c.button(MouseButton::Left, ElementState::Released);
        let before = c.camera;
        c.button(MouseButton::Right, ElementState::Pressed);
        c.cursor(50.0, 42.0, 64);
        assert!((c.camera.target - before.target).length() > 0.1);
        assert!(((c.camera.eye - c.camera.target) - (before.eye - before.target)).length() < 1e-4);
    }

    #[test]
    fn the_wheel_zooms_and_fly_keys_move_with_shift_faster() {
        let mut c = controls();
        let d0 = (c.camera.eye - c.camera.target).length();
        c.wheel(MouseScrollDelta::LineDelta(0.0, 2.0));
        let d1 = (c.camera.eye - c.camera.target).length();
        assert!((d1 - d0 * 0.81).abs() < 1e-4, "{d0} → {d1}");
        // Keys do nothing in orbit mode.
        assert!(c.key(KeyCode::KeyW, ElementState::Pressed));
        let before = c.camera;
        c.update(1.0);
        assert_eq!(c.camera, before);
        assert_eq!(c.toggle_mode(), Mode::Fly);
        c.update(0.5);
        let step = (c.camera.eye - before.eye).length();
        assert!((step - 0.5 * FLY_SPEED * 4.0).abs() < 1e-4, "{step}");
        c.set_fast(true);
        let before = c.camera;
        c.update(0.5);
        assert!(((c.camera.eye - before.eye).length() - step * FAST).abs() < 1e-3);
        c.key(KeyCode::KeyW, ElementState::Released);
        let before = c.camera;
        c.update(0.5);
        assert_eq!(c.camera, before, "a released key stops the motion");
        assert!(!c.key(KeyCode::KeyM, ElementState::Pressed));
    }

    #[test]
    fn fly_drag_looks_around_from_the_eye() {
        let mut c = controls();
        c.toggle_mode();
        let start = c.camera;
        c.button(MouseButton::Left, ElementState::Pressed);
        c.cursor(0.0, 0.0, 64);
        c.cursor(40.0, -20.0, 64);
        assert_eq!(c.camera.eye, start.eye);
        assert!((c.camera.target - start.target).length() > 0.1);
    }
}
