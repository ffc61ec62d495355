//! Pinhole camera: right-handed, looking down −Z in view space, vertical
//! field of view in degrees, Vulkan depth range [0, 1].

use glam::{DMat4, Mat4, Vec3};

/// What the passes after the G-buffer need of a camera: the matrix the
/// G-buffer was drawn with and the eye. A host engine passes its own.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// World → clip, depth 0..1, +Y up in clip space (the viewport flips y).
    pub view_proj: Mat4,
    /// The eye, in world space.
    pub eye: Vec3,
}

impl View {
    /// Clip → camera-ray direction: the inverse of the view-projection with
    /// the eye moved to the origin (inverse(view_proj · translate(eye)), in
    /// f64). (x, y, 1, 1) through it is a point along the pixel's ray seen
    /// from the origin, so a shader normalizes it and never subtracts the
    /// eye: unprojecting to the far plane and subtracting the eye instead
    /// cancels terms by ~far/near (10⁶) in f32 and turns the ray by ~1e-3
    /// rad; this way only the matrix's own rounding is left.
    pub fn ray_direction_matrix(&self) -> Mat4 {
        Mat4::from_cols_array(&self.ray_direction_matrix_f64().to_cols_array().map(|v| v as f32))
    }

    /// [`View::ray_direction_matrix`] before its rounding to f32.
    pub fn ray_direction_matrix_f64(&self) -> DMat4 {
        let vp = DMat4::from_cols_array(&self.view_proj.to_cols_array().map(f64::from));
        (vp * DMat4::from_translation(self.eye.as_dvec3())).inverse()
    }
}

/// Largest magnitude of an eye, target or up coordinate: squared distances
/// (and the far plane, 1000 times the distance to the target) stay finite in
/// f32, so the view matrix does too.
pub const MAX_COORDINATE: f32 = 1e18;

/// Smallest extent (largest side of the bounds) of a scene loaded from a
/// file: the camera that frames it sits about 1.2 extents away, well clear
/// of `validate`'s 1e-9 between eye and target. Down to 1.4e-9 a triangle
/// at the origin rendered as the unit one (measured, issue 29).
pub const MIN_SCENE_EXTENT: f32 = 1e-8;

/// Smallest ratio of a scene's extent to its largest coordinate magnitude:
/// the finest voxel grid (512 cells) then has 32 f32 steps a cell. Renders
/// of a triangle placed off the origin, against the unit one (mean error;
/// 0.007 is edge pixels alone): 0.007 at a ratio of 1e-2, 0.011 at 3e-3,
/// 0.024 and 0.040 at 1e-3, 0.097 and values of 18148 at 1e-4.
pub const MIN_SCENE_EXTENT_RATIO: f32 = 1.0 / 512.0;

/// A look-at perspective camera (dirocc's own; a host passes its `View`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Where the camera is, world space.
    pub eye: Vec3,
    /// The point it looks at.
    pub target: Vec3,
    /// The world direction that is up on screen.
    pub up: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
}

/// Narrowest vertical field of view a camera takes, in degrees.
pub const MIN_FOV_Y_DEG: f32 = 1e-3;

impl Camera {
    /// Frames an axis-aligned box: looks at its centre from above and in
    /// front (+Z side, slightly right), far enough that it fills the view.
    pub fn framing(min: Vec3, max: Vec3) -> Camera {
        let centre = (min + max) * 0.5;
        // No floor but f32's: a 1e-3 floor left a scene scaled by 1e-5 a
        // hundredth of the view (bare sky, exit 0). The loader refuses
        // extents below `MIN_SCENE_EXTENT`.
        let radius = ((max - min).length() * 0.5).max(1e-12);
        let fov_y_deg = 45.0f32;
        let distance = radius / (fov_y_deg.to_radians() * 0.5).sin() * 0.9;
        let dir = Vec3::new(0.55, 0.45, 1.0).normalize();
        Camera { eye: centre + dir * distance, target: centre, up: Vec3::Y, fov_y_deg }
    }

    /// Near and far planes from the distance to the target: a depth range
    /// that keeps precision whatever the scene's scale.
    fn planes(&self) -> (f32, f32) {
        let d = (self.target - self.eye).length().max(1e-12);
        (d * 1e-3, d * 1e3)
    }

    /// World → clip for an image `aspect` wide per unit of height.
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

    /// What is wrong with the camera (non-finite, degenerate), if anything.
    pub fn validate(&self) -> Result<(), String> {
        let xyz = |v: Vec3| format!("{:?},{:?},{:?}", v.x, v.y, v.z);
        for (name, v) in [("eye", self.eye), ("target", self.target), ("up vector", self.up)] {
            if !v.abs().cmple(Vec3::splat(MAX_COORDINATE)).all() {
                return Err(format!(
                    "camera {name} {} is out of range: each coordinate must be finite and at most {MAX_COORDINATE:e} in magnitude",
                    xyz(v)
                ));
            }
        }
        let forward = self.target - self.eye;
        if forward.length() < 1e-9 {
            return Err("camera eye and target coincide".into());
        }
        // Too short to square in f32 is as good as zero: it gives no direction.
        if self.up.length_squared() == 0.0 {
            return Err(format!(
                "camera up vector {} is zero; it must point up in the image, e.g. 0,1,0",
                xyz(self.up)
            ));
        }
        if forward.cross(self.up).length() < 1e-9 * forward.length() * self.up.length().max(1e-9) {
            return Err("camera up vector is parallel to the viewing direction".into());
        }
        // Below a thousandth of a degree the projection's 1/tan overflows f32
        // (1e-40 was refused as "the view matrix must be finite").
        if !(self.fov_y_deg >= MIN_FOV_Y_DEG && self.fov_y_deg < 180.0) {
            return Err(format!("vertical field of view {} is not in [{MIN_FOV_Y_DEG}, 180) degrees", self.fov_y_deg));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(eye: Vec3, target: Vec3, up: Vec3) -> Camera {
        Camera { eye, target, up, fov_y_deg: 45.0 }
    }

    #[test]
    fn validate_names_the_bad_vector() {
        let (eye, target, up) = (Vec3::new(0.0, 1.0, 4.0), Vec3::ZERO, Vec3::Y);
        assert_eq!(camera(eye, target, up).validate(), Ok(()));
        let far = Vec3::new(1e30, 0.0, 0.0);
        for (cam, name) in [
            (camera(far, target, up), "camera eye 1e30,0.0,0.0"),
            (camera(eye, -far, up), "camera target -1e30,-0.0,-0.0"),
            (camera(eye, target, far), "camera up vector 1e30,0.0,0.0"),
            (camera(Vec3::new(f32::NAN, 0.0, 0.0), target, up), "camera eye NaN,0.0,0.0"),
            (camera(eye, Vec3::new(0.0, f32::INFINITY, 0.0), up), "camera target 0.0,inf,0.0"),
        ] {
            let err = cam.validate().unwrap_err();
            assert_eq!(
                err,
                format!("{name} is out of range: each coordinate must be finite and at most 1e18 in magnitude")
            );
        }
        // At the limit the view is still finite.
        let edge = camera(Vec3::splat(1e18), Vec3::splat(-1e18), Vec3::new(-1e18, 1e18, 0.0));
        assert_eq!(edge.validate(), Ok(()));
        assert!(edge.view_proj(1.5).is_finite());
    }

    #[test]
    fn validate_names_a_field_of_view_too_narrow_to_project() {
        let mut c = camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y);
        c.fov_y_deg = 1e-40;
        let err = c.validate().unwrap_err();
        assert!(err.contains("field of view") && err.contains("[0.001, 180)"), "{err}");
        c.fov_y_deg = MIN_FOV_Y_DEG;
        c.validate().unwrap();
        assert!(c.view([64, 64]).view_proj.is_finite());
    }

    #[test]
    fn validate_calls_a_zero_up_vector_zero() {
        let (eye, target) = (Vec3::new(0.0, 1.0, 4.0), Vec3::ZERO);
        for up in [Vec3::ZERO, Vec3::new(0.0, -0.0, 0.0), Vec3::new(1e-30, 0.0, 0.0)] {
            let err = camera(eye, target, up).validate().unwrap_err();
            assert!(err.starts_with("camera up vector ") && err.contains("is zero"), "{err}");
            assert!(!err.contains("parallel"), "{err}");
        }
        let err = camera(eye, target, Vec3::new(0.0, -1.0, -4.0)).validate().unwrap_err();
        assert!(err.contains("parallel"), "{err}");
    }
}
