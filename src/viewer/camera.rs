//! Orbit and fly moves as pure functions of a [`Camera`] (eye, target, up,
//! field of view). The viewer keeps the camera `dirocc render` starts from
//! and changes it only when the user moves it, so an untouched view renders
//! exactly the frame `dirocc render` does. The camera's `up` never changes:
//! orbiting and looking turn about it and stop short of its poles.

use crate::camera::Camera;
use glam::Vec3;
use std::f32::consts::PI;

/// Closest the view direction comes to the up axis or its opposite
/// (radians, about 0.6°): past the pole the image would flip over.
pub const POLE_MARGIN: f32 = 0.01;

/// Shortest eye-to-target distance zooming leaves, relative to the scene
/// size, so the view matrix stays invertible.
pub const MIN_DISTANCE: f32 = 1e-4;

fn unit_up(cam: &Camera) -> Vec3 {
    cam.up.normalize_or(Vec3::Y)
}

/// `dir` (unit) turned by `yaw` about `up` (counter-clockwise seen from
/// above) and raised by `pitch` toward `up`, kept `POLE_MARGIN` away from
/// both poles.
pub fn turn(dir: Vec3, up: Vec3, yaw: f32, pitch: f32) -> Vec3 {
    let from_up = dir.dot(up).clamp(-1.0, 1.0).acos();
    let flat = dir - up * dir.dot(up);
    // Straight along the axis the azimuth is undefined: any will do.
    let flat = flat.try_normalize().unwrap_or_else(|| up.any_orthonormal_vector());
    let flat = glam::Quat::from_axis_angle(up, yaw) * flat;
    let angle = (from_up - pitch).clamp(POLE_MARGIN, PI - POLE_MARGIN);
    (up * angle.cos() + flat * angle.sin()).normalize()
}

/// Orbits the eye about the target: `yaw` about the up axis, `pitch` raises
/// the eye toward it. The distance and the target stay.
pub fn orbit(cam: &Camera, yaw: f32, pitch: f32) -> Camera {
    if yaw == 0.0 && pitch == 0.0 {
        return *cam;
    }
    let offset = cam.eye - cam.target;
    let dir = turn(offset.normalize(), unit_up(cam), yaw, pitch);
    Camera { eye: cam.target + dir * offset.length(), ..*cam }
}

/// Scales the eye's distance to the target by `factor` (< 1 comes closer),
/// never below `MIN_DISTANCE · scene_size`.
pub fn zoom(cam: &Camera, factor: f32, scene_size: f32) -> Camera {
    let offset = cam.eye - cam.target;
    let distance = (offset.length() * factor).max(MIN_DISTANCE * scene_size);
    Camera { eye: cam.target + offset.normalize() * distance, ..*cam }
}

/// The camera's right and up axes on screen.
fn screen_axes(cam: &Camera) -> (Vec3, Vec3) {
    let forward = (cam.target - cam.eye).normalize();
    let right = forward.cross(unit_up(cam)).try_normalize().unwrap_or_else(|| forward.any_orthonormal_vector());
    (right, right.cross(forward))
}

/// Slides eye and target together in the image plane by `dx` (right) and
/// `dy` (up), in view heights at the target's distance: dragging by a
/// point moves the target's depth with the cursor.
pub fn pan(cam: &Camera, dx: f32, dy: f32) -> Camera {
    let (right, up) = screen_axes(cam);
    let height = 2.0 * (cam.eye - cam.target).length() * (cam.fov_y_deg.to_radians() * 0.5).tan();
    let shift = (right * dx + up * dy) * height;
    Camera { eye: cam.eye + shift, target: cam.target + shift, ..*cam }
}

/// Turns the view about the eye (mouse-look): `yaw` about the up axis,
/// `pitch` looks up. The eye and the target's distance stay.
pub fn look(cam: &Camera, yaw: f32, pitch: f32) -> Camera {
    if yaw == 0.0 && pitch == 0.0 {
        return *cam;
    }
    let ahead = cam.target - cam.eye;
    let dir = turn(ahead.normalize(), unit_up(cam), yaw, pitch);
    Camera { target: cam.eye + dir * ahead.length(), ..*cam }
}

/// Flies eye and target together: `motion.x` along the camera's right,
/// `motion.y` along the up axis, `motion.z` along the view direction
/// (world units).
pub fn fly(cam: &Camera, motion: Vec3) -> Camera {
    if motion == Vec3::ZERO {
        return *cam;
    }
    let forward = (cam.target - cam.eye).normalize();
    let (right, _) = screen_axes(cam);
    let shift = right * motion.x + unit_up(cam) * motion.y + forward * motion.z;
    Camera { eye: cam.eye + shift, target: cam.target + shift, ..*cam }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> Camera {
        Camera { eye: Vec3::new(2.8, 2.3, 4.4), target: Vec3::new(0.0, 0.45, 0.2), up: Vec3::Y, fov_y_deg: 45.0 }
    }

    fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
        (a - b).length() <= tol
    }

    #[test]
    fn no_move_is_the_same_camera_bit_for_bit() {
        let c = cam();
        assert_eq!(orbit(&c, 0.0, 0.0), c);
        assert_eq!(look(&c, 0.0, 0.0), c);
        assert_eq!(fly(&c, Vec3::ZERO), c);
    }

    #[test]
    fn orbit_keeps_target_and_distance_and_a_full_turn_comes_back() {
        let c = cam();
        let d = (c.eye - c.target).length();
        let o = orbit(&c, 0.7, 0.2);
        assert_eq!(o.target, c.target);
        assert!(((o.eye - o.target).length() - d).abs() < 1e-5 * d);
        assert!(!close(o.eye, c.eye, 0.1));
        // Yaw alone keeps the height above the target.
        let y = orbit(&c, 1.3, 0.0);
        assert!((y.eye.y - c.eye.y).abs() < 1e-5);
        let back = (0..8).fold(c, |c, _| orbit(&c, std::f32::consts::TAU / 8.0, 0.0));
        assert!(close(back.eye, c.eye, 1e-4), "{:?} vs {:?}", back.eye, c.eye);
        // Pitch up raises the eye; pitch down by as much brings it back.
        let up = orbit(&c, 0.0, 0.3);
        assert!(up.eye.y > c.eye.y);
        assert!(close(orbit(&up, 0.0, -0.3).eye, c.eye, 1e-4));
    }

    #[test]
    fn orbit_and_look_stop_short_of_the_poles() {
        let c = cam();
        for pitch in [10.0f32, -10.0] {
            for v in [orbit(&c, 0.0, pitch), look(&c, 0.0, pitch)] {
                let dir = if v.eye == c.eye { v.target - v.eye } else { v.eye - v.target }.normalize();
                let from_up = dir.dot(Vec3::Y).clamp(-1.0, 1.0).acos();
                assert!((POLE_MARGIN * 0.999..=PI - POLE_MARGIN * 0.999).contains(&from_up), "{from_up}");
                v.validate().unwrap();
            }
        }
        // A camera looking straight down still turns, without NaN.
        let down = Camera { eye: Vec3::new(0.0, 5.0, 0.0), target: Vec3::ZERO, ..c };
        let t = orbit(&down, 0.5, -0.5);
        assert!(t.eye.is_finite() && look(&down, 0.5, 0.5).target.is_finite());
    }

    #[test]
    fn zoom_scales_the_distance_and_keeps_a_minimum() {
        let c = cam();
        let d = (c.eye - c.target).length();
        let z = zoom(&c, 0.5, 8.0);
        assert_eq!(z.target, c.target);
        assert!(((z.eye - z.target).length() - d * 0.5).abs() < 1e-5);
        // Same direction.
        assert!(close((z.eye - z.target).normalize(), (c.eye - c.target).normalize(), 1e-6));
        let tiny = (0..200).fold(c, |c, _| zoom(&c, 0.5, 8.0));
        assert!(((tiny.eye - tiny.target).length() - MIN_DISTANCE * 8.0).abs() < 1e-6);
        tiny.validate().unwrap();
    }

    #[test]
    fn pan_and_fly_move_eye_and_target_together() {
        let c = cam();
        let forward = (c.target - c.eye).normalize();
        let p = pan(&c, 0.25, -0.1);
        assert!(close(p.eye - c.eye, p.target - c.target, 1e-5));
        assert!(close((p.target - p.eye).normalize(), forward, 1e-6));
        // The shift lies in the image plane and has the asked size.
        let shift = p.eye - c.eye;
        assert!(shift.dot(forward).abs() < 1e-5);
        let height = 2.0 * (c.eye - c.target).length() * (22.5f32).to_radians().tan();
        assert!((shift.length() - height * (0.25f32.hypot(0.1))).abs() < 1e-4);
        let f = fly(&c, Vec3::new(0.0, 0.0, 1.5));
        assert!(close(f.eye, c.eye + forward * 1.5, 1e-5) && close(f.target, c.target + forward * 1.5, 1e-5));
        let up = fly(&c, Vec3::new(0.0, 2.0, 0.0));
        assert!(close(up.eye, c.eye + Vec3::Y * 2.0, 1e-5));
        let right = fly(&c, Vec3::new(1.0, 0.0, 0.0));
        let r = right.eye - c.eye;
        assert!((r.length() - 1.0).abs() < 1e-5 && r.dot(Vec3::Y).abs() < 1e-5 && r.dot(forward).abs() < 1e-5);
    }

    #[test]
    fn look_keeps_the_eye_and_half_a_turn_faces_back() {
        let c = cam();
        let l = look(&c, PI, 0.0);
        assert_eq!(l.eye, c.eye);
        let (a, b) = ((c.target - c.eye), (l.target - l.eye));
        assert!((a.length() - b.length()).abs() < 1e-4);
        let flat = |v: Vec3| Vec3::new(v.x, 0.0, v.z).normalize();
        assert!(close(flat(a), -flat(b), 1e-5));
        assert!((a.y - b.y).abs() < 1e-4, "the elevation stays");
    }
}
