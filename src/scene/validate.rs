//! Validation: the checks every loaded value passes (finite, positive, in range, a
//! direction, a colour), each error naming the file, the item and the field. The ranges
//! are the named constants of [`limits`](super::limits), which the format docs quote.

use std::path::Path;

use super::format::*;
use crate::error::{Error, Result};
use crate::frame::RenderSettings;
use crate::math::Vec3A;

/// Validation context: which item is being checked.
pub(super) struct Ctx<'a> {
    /// Scene file.
    pub(super) path: &'a Path,
    /// Which item: `entity "ball"`, `render`, `light 2`.
    pub(super) context: String,
}

impl Ctx<'_> {
    pub(super) fn err(&self, field: &str, msg: impl Into<String>) -> Error {
        Error::Invalid {
            path: self.path.to_path_buf(),
            context: self.context.clone(),
            field: field.to_string(),
            msg: msg.into(),
        }
    }

    pub(super) fn finite(&self, field: &str, v: f32) -> Result<f32> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be a finite number, got {v}")))
        }
    }

    pub(super) fn vec3(&self, field: &str, v: V3) -> Result<Vec3A> {
        for x in v {
            if !x.is_finite() {
                return Err(self.err(field, format!("must be finite, got {v:?}")));
            }
        }
        Ok(Vec3A::from_array(v))
    }

    pub(super) fn direction(&self, field: &str, v: V3) -> Result<Vec3A> {
        let d = self.vec3(field, v)?;
        // Scaled first, so huge components do not overflow the length.
        let big = d.abs().max_element();
        if big == 0.0 {
            return Err(self.err(field, "must be a non-zero direction"));
        }
        let d = d / big;
        Ok(d / d.length())
    }

    /// A point or offset: finite, each component within `±MAX_COORD`.
    pub(super) fn coord(&self, field: &str, v: V3) -> Result<Vec3A> {
        let p = self.vec3(field, v)?;
        if p.abs().max_element() > MAX_COORD {
            return Err(self.err(
                field,
                format!(
                    "{v:?} is outside the working range: components must be within ±{MAX_COORD:e}"
                ),
            ));
        }
        Ok(p)
    }

    /// A length (radius, size, distance): positive, within `MIN_LENGTH..=MAX_COORD`.
    pub(super) fn length(&self, field: &str, v: f32) -> Result<f32> {
        let v = self.positive(field, v)?;
        if !(MIN_LENGTH..=MAX_COORD).contains(&v) {
            return Err(self.err(
                field,
                format!("{v:e} is outside the working range: lengths must be within {MIN_LENGTH:e}..={MAX_COORD:e}"),
            ));
        }
        Ok(v)
    }

    /// Angles in degrees (or degrees per second): each within `±MAX_ANGLE`.
    pub(super) fn angles(&self, field: &str, v: V3) -> Result<Vec3A> {
        let a = self.vec3(field, v)?;
        if a.abs().max_element() > MAX_ANGLE {
            return Err(self.err(
                field,
                format!(
                    "{v:?} is outside the working range: angles must be within ±{MAX_ANGLE:e}°"
                ),
            ));
        }
        Ok(a)
    }

    /// A scale: each component's magnitude within `MIN_SCALE..=MAX_SCALE`.
    pub(super) fn scale(&self, field: &str, v: V3) -> Result<Vec3A> {
        let s = self.vec3(field, v)?;
        if s.abs().min_element() == 0.0 {
            return Err(self.err(field, format!("components must be non-zero, got {v:?}")));
        }
        if s.abs().min_element() < MIN_SCALE || s.abs().max_element() > MAX_SCALE {
            return Err(self.err(
                field,
                format!("{v:?} is outside the working range: magnitudes must be within {MIN_SCALE:e}..={MAX_SCALE:e}"),
            ));
        }
        Ok(s)
    }

    /// A light's colour times its intensity: both valid and the product finite.
    pub(super) fn radiance(&self, color: Rgb, intensity: f32) -> Result<Vec3A> {
        let c = self.color("color", color)?;
        let i = self.range("intensity", intensity, 0.0, f32::MAX)?;
        let r = c * i;
        if !r.is_finite() {
            return Err(self.err(
                "intensity",
                format!("{i:e} times the colour {color:?} overflows"),
            ));
        }
        Ok(r)
    }

    pub(super) fn positive(&self, field: &str, v: f32) -> Result<f32> {
        let v = self.finite(field, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be positive, got {v}")))
        }
    }

    pub(super) fn range(&self, field: &str, v: f32, lo: f32, hi: f32) -> Result<f32> {
        let v = self.finite(field, v)?;
        if hi == f32::MAX && v >= lo {
            return Ok(v);
        }
        if hi == f32::MAX {
            return Err(self.err(field, format!("must be >= {lo}, got {}", number(v))));
        }
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be in {lo}..={hi}, got {}", number(v))))
        }
    }

    pub(super) fn color(&self, field: &str, c: Rgb) -> Result<Vec3A> {
        let v = self.vec3(field, c)?;
        if v.min_element() < 0.0 {
            return Err(self.err(field, format!("colour components must be >= 0, got {c:?}")));
        }
        Ok(v)
    }

    pub(super) fn int_range(&self, field: &str, v: u32, lo: u32, hi: u32) -> Result<u32> {
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be in {lo}..={hi}, got {v}")))
        }
    }
}

/// `v` as an error message shows it: in scientific notation when plain digits would be
/// long (1e38, not 39 digits).
fn number(v: f32) -> String {
    if v != 0.0 && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Validates image size, samples and depth (also used for command-line overrides).
pub fn validate_settings(s: &RenderSettings, path: &Path) -> Result<()> {
    let c = Ctx {
        path,
        context: "render".into(),
    };
    c.int_range("width", s.width, MIN_IMAGE_SIDE, MAX_IMAGE_SIDE)?;
    c.int_range("height", s.height, MIN_IMAGE_SIDE, MAX_IMAGE_SIDE)?;
    c.int_range("samples", s.spp, MIN_SAMPLES, MAX_SAMPLES)?;
    c.int_range("max_depth", s.max_depth, MIN_DEPTH, MAX_DEPTH)?;
    c.range("exposure", s.view.exposure, MIN_EXPOSURE, MAX_EXPOSURE)?;
    if s.frames.start >= s.frames.end {
        return Err(c.err(
            "frames",
            format!("frame range {}..{} is empty", s.frames.start, s.frames.end),
        ));
    }
    Ok(())
}
