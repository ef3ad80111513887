//! The camera: pinhole or thin lens, and the shutter that spreads samples over time.

use crate::math::Ray4;
use crate::math::{Ray, Vec2, Vec3, Vec3A};
use crate::motion::Track;
use crate::sampling::lanes::Points4;
use crate::sampling::warp::concentric_disk_lanes;
use crate::simd::F32Lanes;
use glam::Vec4;

/// How a camera maps directions to film points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// A pinhole or thin lens with the camera's field of view.
    Perspective,
    /// Parallel rays along the view, through a rectangle `height` scene units tall.
    Orthographic {
        /// Height of the viewed rectangle.
        height: f32,
    },
    /// Equirectangular: film x is the longitude (-π at the left, the view direction at
    /// the centre), film y the latitude (π/2 along `up` at the top).
    Panoramic,
}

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
    /// The projection (the field of view and the lens are the perspective one's).
    pub projection: Projection,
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
            projection: Projection::Perspective,
        }
    }

    /// The ray through film point `film` (`[0,1)²`, x right, y down), through lens sample
    /// `lens` (`[0,1)²`), at scene time `time`.
    #[inline]
    pub fn generate_ray(&self, film: Vec2, lens: Vec2, time: f32) -> Ray {
        let (o, d) = self.ray_lanes(film.x, film.y, lens.x, lens.y);
        Ray::new(Vec3A::from(o), Vec3A::from(d), time)
    }

    /// The rays beside `ray` (made by [`Camera::generate_ray`] through film point `film`
    /// and lens sample `lens`) through the film points `step.x` to the right and
    /// `step.y` down, as (origin, direction) pairs whose directions are at the scale of
    /// `ray.dir` to first order (not normalised): its ray differentials. Closed forms
    /// for perspective and orthographic cameras (no second ray is generated).
    pub fn differentials(
        &self,
        ray: &Ray,
        film: Vec2,
        lens: Vec2,
        step: Vec2,
    ) -> [(Vec3A, Vec3A); 2] {
        let (o, d) = (ray.origin, ray.dir);
        match self.projection {
            Projection::Perspective => {
                // The pinhole direction `D` (with `D · forward = 1`) moves by `δ` per film
                // step; through the same lens point the ray's direction, at the ray's
                // scale (`D / |D|`, or with a lens `(F - o) / |F - o|`, both
                // `(d · forward)` per unit of `D`), moves by `δ (d · forward)`.
                let span = 2.0 * self.tan_half_fov * d.dot(self.forward);
                [
                    (o, d + self.right * (span * self.aspect * step.x)),
                    (o, d - self.up * (span * step.y)),
                ]
            }
            Projection::Orthographic { height } => [
                (o + self.right * (height * self.aspect * step.x), d),
                (o - self.up * (height * step.y), d),
            ],
            Projection::Panoramic => {
                let rx = self.generate_ray(film + Vec2::new(step.x, 0.0), lens, ray.time);
                let ry = self.generate_ray(film + Vec2::new(0.0, step.y), lens, ray.time);
                [(rx.origin, rx.dir), (ry.origin, ry.dir)]
            }
        }
    }

    /// [`Camera::differentials`] of four rays in lanes (origins `o` and directions `d`
    /// per axis), with the same operations lane by lane: `[rx, ry]` as (origins,
    /// directions) per axis. `None` for the panoramic projection (which generates its
    /// neighbours: see [`Camera::differentials`] ray by ray).
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    pub fn differentials4(
        &self,
        o: &[Vec4; 3],
        d: &[Vec4; 3],
        step: Vec2,
    ) -> Option<[([Vec4; 3], [Vec4; 3]); 2]> {
        let (right, up): ([Vec4; 3], [Vec4; 3]) = (splat3(self.right), splat3(self.up));
        match self.projection {
            Projection::Perspective => {
                let span = Vec4::splat(2.0 * self.tan_half_fov)
                    * crate::math::dot4(*d, splat3::<Vec4>(self.forward));
                let (sx, sy) = (span * self.aspect * step.x, span * step.y);
                Some([
                    (*o, [0, 1, 2].map(|a| d[a] + right[a] * sx)),
                    (*o, [0, 1, 2].map(|a| d[a] - up[a] * sy)),
                ])
            }
            Projection::Orthographic { height } => {
                let (sx, sy) = (height * self.aspect * step.x, height * step.y);
                Some([
                    ([0, 1, 2].map(|a| o[a] + right[a] * sx), *d),
                    ([0, 1, 2].map(|a| o[a] - up[a] * sy), *d),
                ])
            }
            Projection::Panoramic => None,
        }
    }

    /// The camera carried by `m` (a parent's object-to-world transform): its lens centre
    /// as a point, its frame as directions (re-orthonormalised), its focus distance
    /// along the scaled view direction.
    pub fn transformed(&self, m: &crate::math::Affine3A) -> Camera {
        let f = m.transform_vector3a(self.forward);
        let forward = f.normalize_or(self.forward);
        let up_hint = m.transform_vector3a(self.up);
        let right = forward.cross(up_hint).normalize_or(self.right);
        Camera {
            position: m.transform_point3a(self.position),
            forward,
            right,
            up: right.cross(forward),
            focus_distance: self.focus_distance * f.length(),
            ..*self
        }
    }

    /// Where world point `p` appears on the film (`[0,1)²` inside the image, x right, y
    /// down), through the lens centre: the pinhole image, and for a thin lens the centre
    /// of the point's circle of confusion. `None` for points not in front of the lens.
    pub fn project(&self, p: Vec3A) -> Option<Vec2> {
        let v = p - self.position;
        let z = v.dot(self.forward);
        let (x, y) = (v.dot(self.right), v.dot(self.up));
        let (sx, sy) = match self.projection {
            Projection::Perspective => {
                if z.is_nan() || z <= 0.0 {
                    return None;
                }
                (
                    x / (z * self.tan_half_fov * self.aspect),
                    y / (z * self.tan_half_fov),
                )
            }
            Projection::Orthographic { height } => {
                if z.is_nan() || z < 0.0 {
                    return None;
                }
                let half = 0.5 * height;
                (x / (half * self.aspect), y / half)
            }
            Projection::Panoramic => {
                let r = v.length();
                if r.is_nan() || r <= 0.0 {
                    return None;
                }
                (
                    x.atan2(z) * std::f32::consts::FRAC_1_PI,
                    (y / r).clamp(-1.0, 1.0).asin() * (2.0 * std::f32::consts::FRAC_1_PI),
                )
            }
        };
        Some(Vec2::new(0.5 * (sx + 1.0), 0.5 * (1.0 - sy)))
    }

    /// The rays of [`Camera::generate_ray`] for four film points (`film_x`, `film_y`), lens
    /// samples and times at once, lanes as rays: the same kernel at four lanes, so the
    /// same rays bit for bit, in a quarter of the instructions. Also returns them as a
    /// packet for [`Geometry::intersect4_packet`](crate::accel::Geometry::intersect4_packet).
    /// Inlined into the camera batch, which writes the rays in place.
    #[inline(always)]
    pub fn generate_rays4(
        &self,
        film_x: Vec4,
        film_y: Vec4,
        lens: Points4,
        time: Vec4,
    ) -> ([Ray; 4], Ray4) {
        let (o, d) = self.ray_lanes(film_x, film_y, lens.x, lens.y);
        let rays = std::array::from_fn(|k| {
            Ray::new(
                Vec3A::new(o[0][k], o[1][k], o[2][k]),
                Vec3A::new(d[0][k], d[1][k], d[2][k]),
                time[k],
            )
        });
        (rays, Ray4::from_lanes(o, d, Vec4::INFINITY))
    }

    /// The kernel of [`Camera::generate_ray`], per lane: ray origins and unit directions
    /// (per axis) through film points `(film_x, film_y)` and lens samples
    /// `(lens_x, lens_y)`.
    #[inline(always)]
    fn ray_lanes<F: F32Lanes>(
        &self,
        film_x: F,
        film_y: F,
        lens_x: F,
        lens_y: F,
    ) -> ([F; 3], [F; 3]) {
        let [fx, fy, fz] = splat3::<F>(self.forward);
        let [rx, ry, rz] = splat3::<F>(self.right);
        let [ux, uy, uz] = splat3::<F>(self.up);
        let [px, py, pz] = splat3::<F>(self.position);
        let (one, two) = (F::splat(1.0), F::splat(2.0));
        match self.projection {
            Projection::Perspective => {}
            Projection::Orthographic { height } => {
                // From the film rectangle through the lens centre, along the view.
                let half = F::splat(0.5 * height);
                let sx = (two * film_x - one) * half * F::splat(self.aspect);
                let sy = (one - two * film_y) * half;
                let o = [
                    px + sx * rx + sy * ux,
                    py + sx * ry + sy * uy,
                    pz + sx * rz + sy * uz,
                ];
                return (o, [fx, fy, fz]);
            }
            Projection::Panoramic => {
                use std::f32::consts::{PI, TAU};
                let lon = (film_x - F::splat(0.5)) * F::splat(TAU);
                let lat = (F::splat(0.5) - film_y) * F::splat(PI);
                let (sin_lon, cos_lon) = (lon.map(f32::sin), lon.map(f32::cos));
                let (sin_lat, cos_lat) = (lat.map(f32::sin), lat.map(f32::cos));
                let (a, b) = (cos_lat * sin_lon, cos_lat * cos_lon);
                let d = [
                    a * rx + sin_lat * ux + b * fx,
                    a * ry + sin_lat * uy + b * fy,
                    a * rz + sin_lat * uz + b * fz,
                ];
                let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                return ([px, py, pz], [d[0] / len, d[1] / len, d[2] / len]);
            }
        }
        let t = F::splat(self.tan_half_fov);
        let sx = (two * film_x - one) * t * F::splat(self.aspect);
        let sy = (one - two * film_y) * t;
        let mut d = [
            fx + sx * rx + sy * ux,
            fy + sx * ry + sy * uy,
            fz + sx * rz + sy * uz,
        ];
        let mut o = [px, py, pz];
        if self.aperture > 0.0 {
            // Thin lens: every ray through the lens meets the pinhole ray on the focus plane.
            let fd = F::splat(self.focus_distance);
            let focus = [px + d[0] * fd, py + d[1] * fd, pz + d[2] * fd];
            let (dx, dy) = concentric_disk_lanes(lens_x, lens_y);
            let a = F::splat(self.aperture);
            let (dx, dy) = (dx * a, dy * a);
            o = [
                px + dx * rx + dy * ux,
                py + dx * ry + dy * uy,
                pz + dx * rz + dy * uz,
            ];
            d = [focus[0] - o[0], focus[1] - o[1], focus[2] - o[2]];
        }
        // `d / |d|` written out, the length from ((x² + y²) + z²), then a division (glam's
        // `normalize` multiplies by the reciprocal on some backends).
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        (o, [d[0] / len, d[1] / len, d[2] / len])
    }
}

/// The components of `v`, each in all lanes.
#[inline(always)]
fn splat3<F: F32Lanes>(v: Vec3A) -> [F; 3] {
    [F::splat(v.x), F::splat(v.y), F::splat(v.z)]
}

/// A camera that may move: keyed position and look-at point, evaluated per camera sample
/// at the sample's time (so camera motion blurs the whole image, as a panning camera does).
#[derive(Clone, Debug)]
pub struct CameraRig {
    /// The camera when nothing is keyed (and the fallback for degenerate keyed poses).
    pub base: Camera,
    /// Up hint.
    pub up: Vec3A,
    /// Vertical field of view, degrees.
    pub fov: f32,
    /// Focus distance; `None` keeps the look-at point in focus as the camera moves.
    pub focus_distance: Option<f32>,
    /// Keyed lens position.
    pub position: Option<Track<Vec3>>,
    /// Keyed look-at point.
    pub look_at: Option<Track<Vec3>>,
    /// Authored look-at point (used when only the position is keyed).
    pub look_at_point: Vec3A,
    /// Where the entity the camera is mounted on is during the shutter (the camera's
    /// values are in its space); `None` when there is none, or when it is fixed and
    /// already applied to `base` ([`CameraRig::mounted`]).
    pub parent: Option<crate::motion::Placement>,
    /// Keyed field of view (degrees, in `x`).
    pub fov_keys: Option<Track<Vec3>>,
    /// Keyed lens radius (in `x`).
    pub aperture_keys: Option<Track<Vec3>>,
    /// Keyed focus distance (in `x`).
    pub focus_keys: Option<Track<Vec3>>,
}

impl CameraRig {
    /// True when the camera changes with time (it moves, or a lens value is keyed).
    pub fn is_moving(&self) -> bool {
        self.keyed() || self.parent.is_some()
    }

    /// Whether anything of the camera's own is keyed.
    fn keyed(&self) -> bool {
        self.position.is_some()
            || self.look_at.is_some()
            || self.fov_keys.is_some()
            || self.aperture_keys.is_some()
            || self.focus_keys.is_some()
    }

    /// Whether any camera ray goes through a lens of some size (its samples then draw
    /// lens positions).
    pub fn has_lens(&self) -> bool {
        self.base.aperture > 0.0
            || self
                .aperture_keys
                .as_ref()
                .is_some_and(|t| t.keys.iter().any(|(_, v)| v.x > 0.0))
    }

    /// The rig mounted on an entity at `parent`: a fixed parent without keys is applied
    /// to the base camera once; otherwise the camera is placed at every sample's time.
    pub fn mounted(mut self, parent: Option<crate::motion::Placement>) -> CameraRig {
        match parent {
            None => {}
            Some(crate::motion::Placement::Static {
                object_from_world, ..
            }) if !self.keyed() => {
                self.base = self.base.transformed(&object_from_world.inverse());
            }
            Some(p) => self.parent = Some(p),
        }
        self
    }

    /// The camera at scene time `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Camera {
        if !self.is_moving() {
            return self.base;
        }
        let local = self.local_at(t);
        match &self.parent {
            None => local,
            Some(p) => local.transformed(&p.world_from_object(t)),
        }
    }

    /// The camera at scene time `t` in its parent's space (the world's without one).
    fn local_at(&self, t: f32) -> Camera {
        if !self.keyed() {
            return self.base;
        }
        let pos = self
            .position
            .as_ref()
            .map_or(self.base.position, |k| k.eval(t).into());
        let target = self
            .look_at
            .as_ref()
            .map_or(self.look_at_point, |k| k.eval(t).into());
        let forward = target - pos;
        if forward.length_squared() == 0.0 || forward.normalize().cross(self.up).length() < 1e-6 {
            return Camera {
                position: pos,
                ..self.base
            };
        }
        // Keyed lens values, kept in their ranges (a smooth curve may overshoot a key).
        let keyed = |k: &Option<Track<Vec3>>| k.as_ref().map(|k| k.eval(t).x);
        let fov = keyed(&self.fov_keys).map_or(self.fov, |f| f.clamp(1e-3, 179.9));
        let mut cam = Camera::look_at(pos, target, self.up, fov, self.base.aspect);
        cam.projection = self.base.projection;
        cam.aperture = keyed(&self.aperture_keys).map_or(self.base.aperture, |a| a.max(0.0));
        cam.focus_distance = keyed(&self.focus_keys)
            .map(|f| f.max(1e-6))
            .or(self.focus_distance)
            .unwrap_or(forward.length());
        cam
    }
}

/// The validated camera parameters (the camera itself also needs the image aspect).
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSetup {
    /// Lens centre.
    pub position: Vec3A,
    /// Point looked at.
    pub look_at: Vec3A,
    /// Up hint.
    pub up: Vec3A,
    /// Vertical field of view, degrees.
    pub fov: f32,
    /// The projection.
    pub projection: Projection,
    /// Lens radius.
    pub aperture: f32,
    /// Distance to the focus plane; `None`: the distance to the look-at point.
    pub focus_distance: Option<f32>,
    /// Shutter open, fraction of the frame interval.
    pub shutter_open: f32,
    /// Shutter close, fraction of the frame interval.
    pub shutter_close: f32,
    /// Keyed position.
    pub position_track: Option<Track<Vec3>>,
    /// Keyed look-at point.
    pub look_at_track: Option<Track<Vec3>>,
    /// Keyed field of view (degrees, in `x`).
    pub fov_track: Option<Track<Vec3>>,
    /// Keyed lens radius (in `x`).
    pub aperture_track: Option<Track<Vec3>>,
    /// Keyed focus distance (in `x`).
    pub focus_track: Option<Track<Vec3>>,
    /// Keyed shutter open (in `x`).
    pub shutter_open_track: Option<Track<Vec3>>,
    /// Keyed shutter close (in `x`).
    pub shutter_close_track: Option<Track<Vec3>>,
}

impl CameraSetup {
    /// When the shutter opens and closes (fractions of the frame interval) for the frame
    /// starting at scene time `t`: keyed values at `t`, a close before the open taken as
    /// the open.
    pub fn shutter_at(&self, t: f32) -> (f32, f32) {
        let keyed = |k: &Option<Track<Vec3>>, v: f32| k.as_ref().map_or(v, |k| k.eval(t).x);
        let open = keyed(&self.shutter_open_track, self.shutter_open).clamp(0.0, 1.0);
        let close = keyed(&self.shutter_close_track, self.shutter_close).clamp(open, 1.0);
        (open, close)
    }

    /// The camera for images of `width` x `height` pixels.
    pub fn camera(&self, width: u32, height: u32) -> CameraRig {
        let aspect = width as f32 / height as f32;
        let mut base = Camera::look_at(self.position, self.look_at, self.up, self.fov, aspect);
        base.projection = self.projection;
        base.aperture = self.aperture;
        base.focus_distance = self
            .focus_distance
            .unwrap_or((self.look_at - self.position).length());
        CameraRig {
            base,
            up: self.up,
            fov: self.fov,
            focus_distance: self.focus_distance,
            position: self.position_track.clone(),
            look_at: self.look_at_track.clone(),
            look_at_point: self.look_at,
            parent: None,
            fov_keys: self.fov_track.clone(),
            aperture_keys: self.aperture_track.clone(),
            focus_keys: self.focus_track.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pinhole, a thin-lens and an orthographic camera looking from one place at `target`.
    fn cameras(target: Vec3A) -> [Camera; 3] {
        let pinhole = Camera::look_at(Vec3A::new(0.3, 1.0, 4.0), target, Vec3A::Y, 40.0, 1.5);
        let mut lens = pinhole;
        lens.aperture = 0.2;
        lens.focus_distance = 3.0;
        let mut ortho = pinhole;
        ortho.projection = Projection::Orthographic { height: 3.0 };
        [pinhole, lens, ortho]
    }

    /// The closed-form differentials point where the neighbouring pixels' rays do.
    #[test]
    fn differentials_match_the_neighbouring_rays() {
        let step = Vec2::new(1.0 / 640.0, 1.0 / 480.0);
        for cam in cameras(Vec3A::new(0.0, 0.2, 0.0)) {
            for (film, u) in [
                (Vec2::new(0.5, 0.5), Vec2::new(0.5, 0.5)),
                (Vec2::new(0.1, 0.8), Vec2::new(0.9, 0.2)),
                (Vec2::new(0.97, 0.03), Vec2::new(0.1, 0.7)),
            ] {
                let ray = cam.generate_ray(film, u, 0.0);
                let [(ox, dx), (oy, dy)] = cam.differentials(&ray, film, u, step);
                let rx = cam.generate_ray(film + Vec2::new(step.x, 0.0), u, 0.0);
                let ry = cam.generate_ray(film + Vec2::new(0.0, step.y), u, 0.0);
                for (o, d, r) in [(ox, dx, rx), (oy, dy, ry)] {
                    assert!((o - r.origin).length() < 1e-5, "{cam:?}");
                    let turn = (d.normalize() - r.dir).length();
                    let moved = (r.dir - ray.dir).length();
                    // Exact to first order: the error is a small part of the step.
                    assert!(turn < 2e-3 * moved.max(1e-3) + 1e-6, "{turn} of {moved}");
                }
            }
        }
    }

    /// The differentials of four rays in lanes are those of each ray alone, bit for bit,
    /// for a pinhole, a thin lens and an orthographic camera; the panoramic projection
    /// has none in lanes.
    #[test]
    fn differentials_in_lanes_are_the_rays_ones_bit_for_bit() {
        let step = Vec2::new(0.7 / 640.0, 0.7 / 480.0);
        let bits = |v: Vec3A| v.to_array().map(f32::to_bits);
        let all = cameras(Vec3A::new(-0.2, 0.2, 0.1));
        for cam in all {
            for i in 0..50 {
                let at = |k: usize| {
                    let f = (i * 4 + k) as f32;
                    (
                        Vec2::new((f * 0.618_034).fract(), (f * 0.414_214).fract()),
                        Vec2::new((f * 0.732_051).fract(), (f * 0.236_068).fract()),
                    )
                };
                let rays: [Ray; 4] =
                    std::array::from_fn(|k| cam.generate_ray(at(k).0, at(k).1, 0.0));
                let o = crate::math::to_lanes3(rays.map(|r| r.origin));
                let d = crate::math::to_lanes3(rays.map(|r| r.dir));
                let lanes = cam.differentials4(&o, &d, step).unwrap();
                for (k, ray) in rays.iter().enumerate() {
                    let alone = cam.differentials(ray, at(k).0, at(k).1, step);
                    for (j, (o, d)) in lanes.iter().enumerate() {
                        let lane = |v: &[Vec4; 3]| Vec3A::new(v[0][k], v[1][k], v[2][k]);
                        assert_eq!(bits(lane(o)), bits(alone[j].0), "{cam:?}");
                        assert_eq!(bits(lane(d)), bits(alone[j].1), "{cam:?}");
                    }
                }
            }
        }
        let mut pano = all[0];
        pano.projection = Projection::Panoramic;
        let z = [Vec4::ZERO; 3];
        assert!(pano.differentials4(&z, &z, step).is_none());
    }
}
