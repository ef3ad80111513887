//! Ray counters, kept per tile and summed in a fixed order.

use std::ops::AddAssign;

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayStats {
    /// Eye rays.
    pub camera: u64,
    /// Shadow (visibility) rays.
    pub shadow: u64,
    /// Mirror / Fresnel reflection rays.
    pub reflection: u64,
    /// Refraction rays.
    pub refraction: u64,
    /// Samples dropped because they were not finite (should stay 0).
    pub non_finite: u64,
}

impl RayStats {
    /// All rays.
    pub fn total(&self) -> u64 {
        self.camera + self.shadow + self.reflection + self.refraction
    }
}

impl AddAssign for RayStats {
    fn add_assign(&mut self, o: Self) {
        self.camera += o.camera;
        self.shadow += o.shadow;
        self.reflection += o.reflection;
        self.refraction += o.refraction;
        self.non_finite += o.non_finite;
    }
}
