//! Translation–rotation–scale transforms and the two matrices every instance needs:
//! `world_from_object` (placing points) and `object_from_world` (taking rays into the
//! object's local space, where intersection is generic).

use crate::math::{Affine3A, Mat3A, Quat, Vec3, Vec3A};

/// A TRS transform: object points are scaled, then rotated, then translated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// World-space position of the object's origin.
    pub translation: Vec3,
    /// Orientation (unit quaternion).
    pub rotation: Quat,
    /// Non-uniform scale along the object's axes; every component non-zero.
    pub scale: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// No translation, rotation or scale.
    pub const IDENTITY: Transform = Transform {
        translation: Vec3::ZERO,
        rotation: Quat::IDENTITY,
        scale: Vec3::ONE,
    };

    /// Maps object-space points to world space.
    #[inline]
    pub fn world_from_object(&self) -> Affine3A {
        Affine3A::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }

    /// Maps world-space points to object space (the exact inverse of
    /// [`world_from_object`](Self::world_from_object), computed without a general inverse).
    #[inline]
    pub fn object_from_world(&self) -> Affine3A {
        let r_t = Mat3A::from_quat(self.rotation).transpose();
        // The reciprocal in three lanes, then widened: `Vec3A::from(scale).recip()` may
        // divide whatever follows `scale` in memory in its unused fourth lane, and a
        // denormal there costs a microcode assist on every use of the matrix.
        let inv_s = Vec3A::from(self.scale.recip());
        // diag(1/s) * R^T: scale the rows of R^T.
        let m = Mat3A::from_cols(r_t.x_axis * inv_s, r_t.y_axis * inv_s, r_t.z_axis * inv_s);
        let translation = -(m * Vec3A::from(self.translation));
        Affine3A {
            matrix3: m,
            translation,
        }
    }
}

/// Transforms an object-space normal to world space given `object_from_world`
/// (normals transform by the inverse transpose). The result is normalised.
#[inline]
pub fn normal_to_world(object_from_world: &Affine3A, n: Vec3A) -> Vec3A {
    (object_from_world.matrix3.transpose() * n).normalize()
}
