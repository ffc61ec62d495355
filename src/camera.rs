//! Pinhole camera: right-handed, looking down −Z in view space, vertical
//! field of view in degrees, Vulkan depth range [0, 1].

use glam::{Mat4, Vec3};

/// What the passes after the G-buffer need of a camera: the matrix the
/// G-buffer was drawn with and the eye. A host engine passes its own.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// World → clip, depth 0..1, +Y up in clip space (the viewport flips y).
    pub view_proj: Mat4,
    pub eye: Vec3,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    pub fov_y_deg: f32,
}

impl Camera {
    /// Frames an axis-aligned box: looks at its centre from above and in
    /// front (+Z side, slightly right), far enough that it fills the view.
    pub fn framing(min: Vec3, max: Vec3) -> Camera {
        let centre = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(1e-3);
        let fov_y_deg = 45.0f32;
        let distance = radius / (fov_y_deg.to_radians() * 0.5).sin() * 0.9;
        let dir = Vec3::new(0.55, 0.45, 1.0).normalize();
        Camera { eye: centre + dir * distance, target: centre, up: Vec3::Y, fov_y_deg }
    }

    /// Near and far planes from the distance to the target: a depth range
    /// that keeps precision whatever the scene's scale.
    fn planes(&self) -> (f32, f32) {
        let d = (self.target - self.eye).length().max(1e-6);
        (d * 1e-3, d * 1e3)
    }

    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let (near, far) = self.planes();
        // Depth 0..1 with +Y up in clip space (glam's "directx" convention,
        // the former `Mat4::perspective_rh`); the viewport handles Vulkan's y.
        let proj = glam::camera::rh::proj::directx::perspective(self.fov_y_deg.to_radians(), aspect, near, far);
        let view = glam::camera::rh::view::look_at_mat4(self.eye, self.target, self.up);
        proj * view
    }

    /// The view of an image of `size` pixels.
    pub fn view(&self, size: [u32; 2]) -> View {
        View { view_proj: self.view_proj(size[0] as f32 / size[1].max(1) as f32), eye: self.eye }
    }

    pub fn validate(&self) -> Result<(), String> {
        let forward = self.target - self.eye;
        if !(self.eye.is_finite() && self.target.is_finite() && self.up.is_finite()) {
            return Err("camera eye, target and up must be finite".into());
        }
        if forward.length() < 1e-9 {
            return Err("camera eye and target coincide".into());
        }
        if forward.cross(self.up).length() < 1e-9 * forward.length() * self.up.length().max(1e-9) {
            return Err("camera up vector is parallel to the viewing direction".into());
        }
        if !(self.fov_y_deg > 0.0 && self.fov_y_deg < 180.0) {
            return Err(format!("vertical field of view {} is not in (0, 180) degrees", self.fov_y_deg));
        }
        Ok(())
    }
}
