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
        let len = d.length();
        if len == 0.0 || !len.is_finite() {
            return Err(self.err(field, "must be a non-zero direction"));
        }
        Ok(d / len)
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
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be in {lo}..={hi}, got {v}")))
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
    if s.frames.start >= s.frames.end {
        return Err(c.err(
            "frames",
            format!("frame range {}..{} is empty", s.frames.start, s.frames.end),
        ));
    }
    Ok(())
}
