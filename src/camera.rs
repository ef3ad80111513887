//! The camera: pinhole or thin lens, and the shutter that spreads samples over time.

use crate::math::{Ray, Vec2, Vec3A};
use crate::sampling::warp::concentric_disk;

/// A camera ready to generate rays: an orthonormal frame plus lens parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Centre of the lens.
    pub position: Vec3A,
    /// Unit view direction.
    pub forward: Vec3A,
    /// Unit right vector.
    pub right: Vec3A,
    /// Unit up vector (orthogonal to `forward` and `right`).
    pub up: Vec3A,
    /// tan(vertical field of view / 2).
    pub tan_half_fov: f32,
    /// Width / height of the image.
    pub aspect: f32,
    /// Lens radius in scene units (0: pinhole).
    pub aperture: f32,
    /// Distance along `forward` of the plane in focus.
    pub focus_distance: f32,
}

impl Camera {
    /// A camera at `position` looking at `look_at`, `up` giving the roll. The caller
    /// guarantees the directions are valid (the loader checks them).
    pub fn look_at(
        position: Vec3A,
        look_at: Vec3A,
        up: Vec3A,
        vfov_degrees: f32,
        aspect: f32,
    ) -> Camera {
        let forward = (look_at - position).normalize();
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        Camera {
            position,
            forward,
            right,
            up,
            tan_half_fov: (0.5 * vfov_degrees.to_radians()).tan(),
            aspect,
            aperture: 0.0,
            focus_distance: (look_at - position).length(),
        }
    }

    /// The ray through film point `film` (`[0,1)²`, x right, y down), through lens sample
    /// `lens` (`[0,1)²`), at scene time `time`.
    #[inline]
    pub fn generate_ray(&self, film: Vec2, lens: Vec2, time: f32) -> Ray {
        let sx = (2.0 * film.x - 1.0) * self.tan_half_fov * self.aspect;
        let sy = (1.0 - 2.0 * film.y) * self.tan_half_fov;
        let dir = self.forward + sx * self.right + sy * self.up;
        if self.aperture <= 0.0 {
            return Ray::new(self.position, dir.normalize(), time);
        }
        // Thin lens: every ray through the lens meets the pinhole ray on the focus plane.
        let focus = self.position + dir * self.focus_distance;
        let d = concentric_disk(lens) * self.aperture;
        let origin = self.position + d.x * self.right + d.y * self.up;
        Ray::new(origin, (focus - origin).normalize(), time)
    }
}
