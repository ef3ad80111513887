//! Small math vocabulary shared by every stage: the ray and the packet of four rays
//! ([`Ray4`], lanes as rays: the camera makes them, the shapes' lane kernels and the
//! packet traversal read them), axis-aligned boxes, orthonormal
//! frames and the robust offset of ray origins that keeps secondary rays from hitting the
//! surface they leave.

use crate::simd::Wide;
pub use glam::{Affine3A, Mat3A, Quat, Vec2, Vec3, Vec3A, Vec4};
pub use obvhs::aabb::Aabb;

/// A ray `origin + t * dir` for `t` in `(0, t_max)`, at scene time `time` (seconds).
///
/// `dir` is not necessarily unit length: rays taken into object space keep the same `t`
/// parametrisation as the world-space ray, so hit distances compare across instances.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Start point.
    pub origin: Vec3A,
    /// Direction (any non-zero length).
    pub dir: Vec3A,
    /// Scene time in seconds; secondary rays inherit it from the camera sample.
    pub time: f32,
    /// Largest accepted hit distance (exclusive).
    pub t_max: f32,
}

/// The rays through the neighbouring pixels (one to the right, one down) that travel
/// beside a ray: its differentials (Igehy 1999), which say how large a pixel is where
/// the ray lands (for texture filtering).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayDiff {
    /// Origin of the ray one pixel to the right.
    pub rx_origin: Vec3A,
    /// Its direction.
    pub rx_dir: Vec3A,
    /// Origin of the ray one pixel down.
    pub ry_origin: Vec3A,
    /// Its direction.
    pub ry_dir: Vec3A,
    /// Where the camera sample lies from the centre of the footprint's pixel, in
    /// footprints (texture lookups centre on the pixel by undoing it; zero centres them
    /// on the sample).
    pub offset: Vec2,
}

/// The [`RayDiff`]s of four rays in SoA form (per axis, lanes as rays).
#[derive(Clone, Copy, Debug)]
pub struct RayDiff4 {
    /// Origins of the rays one pixel to the right.
    pub rx_origin: [Vec4; 3],
    /// Their directions.
    pub rx_dir: [Vec4; 3],
    /// Origins of the rays one pixel down.
    pub ry_origin: [Vec4; 3],
    /// Their directions.
    pub ry_dir: [Vec4; 3],
    /// [`RayDiff::offset`] per axis.
    pub offset: [Vec4; 2],
}

impl RayDiff4 {
    /// Four differentials in lanes.
    #[inline(always)]
    pub fn of(d: &[RayDiff; 4]) -> RayDiff4 {
        RayDiff4 {
            rx_origin: to_lanes3(d.map(|d| d.rx_origin)),
            rx_dir: to_lanes3(d.map(|d| d.rx_dir)),
            ry_origin: to_lanes3(d.map(|d| d.ry_origin)),
            ry_dir: to_lanes3(d.map(|d| d.ry_dir)),
            offset: [0, 1].map(|a| Vec4::from_array(d.map(|d| d.offset[a]))),
        }
    }
}

impl Ray {
    /// A ray with no upper distance bound.
    pub fn new(origin: Vec3A, dir: Vec3A, time: f32) -> Self {
        Ray {
            origin,
            dir,
            time,
            t_max: f32::INFINITY,
        }
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3A {
        self.origin + self.dir * t
    }
}

/// Rays in SoA form, one per lane of `L` ([`Ray4`]; eight in `crate::cpu`).
#[derive(Clone, Copy, Debug)]
pub struct RayPacket<L> {
    /// Origins per axis.
    pub o: [L; 3],
    /// Directions per axis.
    pub d: [L; 3],
    /// Inverse directions per axis.
    pub(crate) inv: [L; 3],
    /// Nearest hit so far per lane (initially the rays' `t_max`).
    pub t: L,
}

/// Four rays in SoA form (lanes are rays).
pub type Ray4 = RayPacket<Vec4>;

impl<L: Wide> RayPacket<L> {
    /// Packs `L::LANES` rays (origin, direction, t_max), as [`Ray4::new`].
    #[inline(always)]
    pub fn of(rays: &[Ray]) -> RayPacket<L> {
        debug_assert_eq!(rays.len(), L::LANES);
        let o = map3([0, 1, 2], |a| L::gather(|k| rays[k].origin[a]));
        // +0.0 for -0.0, as for single rays (see `math::bvh_ray`).
        let d = map3([0, 1, 2], |a| L::gather(|k| rays[k].dir[a] + 0.0));
        RayPacket {
            o,
            d,
            inv: map3(d, |d| L::splat(1.0) / d),
            t: L::gather(|k| rays[k].t_max),
        }
    }
}

impl Ray4 {
    /// Packs four rays (origin, direction, t_max).
    #[inline]
    pub fn new(rays: [(Vec3A, Vec3A, f32); 4]) -> Ray4 {
        let lane = |f: &dyn Fn(&(Vec3A, Vec3A, f32)) -> f32| {
            Vec4::new(f(&rays[0]), f(&rays[1]), f(&rays[2]), f(&rays[3]))
        };
        let o = [lane(&|r| r.0.x), lane(&|r| r.0.y), lane(&|r| r.0.z)];
        // +0.0 for -0.0, as for single rays (see `math::bvh_ray`).
        let d = [
            lane(&|r| r.1.x + 0.0),
            lane(&|r| r.1.y + 0.0),
            lane(&|r| r.1.z + 0.0),
        ];
        Ray4 {
            o,
            d,
            inv: [d[0].recip(), d[1].recip(), d[2].recip()],
            t: lane(&|r| r.2),
        }
    }

    /// Four rays already in SoA form (origins and directions per axis, `t_max` per lane):
    /// the same packet as [`Ray4::new`] on the rays one by one.
    #[inline(always)]
    pub fn from_lanes(o: [Vec4; 3], d: [Vec4; 3], t: Vec4) -> Ray4 {
        let d = d.map(|a| a + Vec4::ZERO);
        Ray4 {
            o,
            d,
            inv: [d[0].recip(), d[1].recip(), d[2].recip()],
            t,
        }
    }
}

impl<L: Wide> RayPacket<L> {
    /// The rays in the space `m` maps to (origins and directions), with the operations
    /// of glam's `transform_point3a` and `transform_vector3a` per lane.
    #[inline(always)]
    pub fn transformed(&self, m: &Affine3A) -> ([L; 3], [L; 3]) {
        transform_lanes(m, &self.o, &self.d)
    }
}

/// Points `o` and vectors `d` (per axis, lanes as rays) in the space `m` maps to, with
/// the operations of glam's `transform_point3a` and `transform_vector3a` per lane.
#[inline(always)]
pub fn transform_lanes<L: Wide>(m: &Affine3A, o: &[L; 3], d: &[L; 3]) -> ([L; 3], [L; 3]) {
    (transform_points_lanes(m, o), transform_vectors_lanes(m, d))
}

/// `a.map(f)` for three elements, always inlined. Lane code generic over
/// [`Wide`] uses it instead of arrays' `map`, which the compiler does not always inline:
/// a closure left out of line cannot inline the AVX intrinsics of `crate::cpu`'s lanes,
/// and each of their operations becomes a call.
#[inline(always)]
pub fn map3<T, U>([x, y, z]: [T; 3], mut f: impl FnMut(T) -> U) -> [U; 3] {
    [f(x), f(y), f(z)]
}

/// Vectors `v` (per axis, lanes as vectors) under `m`'s matrix, with the operations of
/// glam's `transform_vector3a` per lane.
#[inline(always)]
pub fn transform_vectors_lanes<L: Wide>(m: &Affine3A, v: &[L; 3]) -> [L; 3] {
    let (x, y, z) = (m.matrix3.x_axis, m.matrix3.y_axis, m.matrix3.z_axis);
    map3([0, 1, 2], |c| {
        L::splat(x[c]) * v[0] + L::splat(y[c]) * v[1] + L::splat(z[c]) * v[2]
    })
}

/// Points `p` (per axis, lanes as points) under `m`, with the operations of glam's
/// `transform_point3a` per lane.
#[inline(always)]
pub fn transform_points_lanes<L: Wide>(m: &Affine3A, p: &[L; 3]) -> [L; 3] {
    let v = transform_vectors_lanes(m, p);
    map3([0, 1, 2], |c| v[c] + L::splat(m.translation[c]))
}

/// Four vectors in SoA form: their x, y and z components as lanes (a 4x4 transpose
/// without the fourth row).
#[inline(always)]
pub fn to_lanes3(v: [Vec3A; 4]) -> [Vec4; 3] {
    #[cfg(target_arch = "x86_64")]
    {
        use safe_arch::*;
        let [a, b, c, d] = v.map(|v| m128(v.into()));
        let (ab_lo, cd_lo) = (unpack_low_m128(a, b), unpack_low_m128(c, d));
        let ab_hi = unpack_high_m128(a, b);
        let cd_hi = unpack_high_m128(c, d);
        [
            move_low_high_m128(ab_lo, cd_lo),
            move_high_low_m128(cd_lo, ab_lo),
            move_low_high_m128(ab_hi, cd_hi),
        ]
        .map(|m| Vec4::from(m.0))
    }
    #[cfg(not(target_arch = "x86_64"))]
    [0, 1, 2].map(|a| Vec4::new(v[0][a], v[1][a], v[2][a], v[3][a]))
}

/// [`to_lanes3`] undone: the four vectors of x, y and z lanes.
#[inline(always)]
pub fn from_lanes3(v: [Vec4; 3]) -> [Vec3A; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        use safe_arch::*;
        let [x, y, z] = v.map(|v| m128(v.into()));
        let zero = zeroed_m128();
        let (xy_lo, z_lo) = (unpack_low_m128(x, y), unpack_low_m128(z, zero));
        let (xy_hi, z_hi) = (unpack_high_m128(x, y), unpack_high_m128(z, zero));
        [
            move_low_high_m128(xy_lo, z_lo),
            move_high_low_m128(z_lo, xy_lo),
            move_low_high_m128(xy_hi, z_hi),
            move_high_low_m128(z_hi, xy_hi),
        ]
        .map(|m| Vec3A::from(m.0))
    }
    #[cfg(not(target_arch = "x86_64"))]
    std::array::from_fn(|k| Vec3A::new(v[0][k], v[1][k], v[2][k]))
}

/// The components of `v`, each in all lanes of one [`Wide`] value.
#[inline(always)]
pub fn splat3<L: Wide>(v: Vec3A) -> [L; 3] {
    [L::splat(v.x), L::splat(v.y), L::splat(v.z)]
}

/// `a·b` lane by lane for three-component vectors in SoA form (lanes as rays).
#[inline(always)]
pub(crate) fn dot4(a: [Vec4; 3], b: [Vec4; 3]) -> Vec4 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The working range of world space: every entity's bounds over every shutter interval
/// must stay within `|x| <= MAX_WORLD` on each axis, or the frame fails naming the
/// entity. Squared extents of world boxes (the BVH builder's surface areas, the
/// intersection tests' dot products) then stay far below `f32::MAX` (3.4e38): 1e12
/// squared is 1e24, and even a million such areas summed stay below 1e31. Precision is
/// the practical bound long before that: at 1e6 units from the origin an f32 resolves
/// 0.06 units, so keep detail near the origin.
pub const MAX_WORLD: f32 = 1.0e12;

/// An obvhs ray (which precomputes the inverse direction) for BVH traversal.
///
/// Negative zeros in `dir` are turned into positive ones: obvhs picks the traversal octant
/// with `d < 0` but inverts `-0.0` to a large negative number, and the mismatch makes the
/// CWBVH node test miss (seen with light directions like `-(0, -1, 0)`).
#[inline(always)]
pub fn bvh_ray(origin: Vec3A, dir: Vec3A, t_max: f32) -> obvhs::ray::Ray {
    obvhs::ray::Ray::new(origin, dir + Vec3A::ZERO, 0.0, t_max)
}

/// Offsets a surface point `p` along the geometric normal `n` (unit, pointing to the side
/// the new ray leaves into) so that a ray starting there does not re-hit the surface.
///
/// The offset is scale aware: it moves `p` by a fixed number of units in the last place of
/// each coordinate, so it grows with the magnitude of the coordinates (and so with the
/// floating-point error of the hit point) instead of using one fixed epsilon. Near the
/// origin, where ulps vanish, a small absolute offset takes over.
/// (Wächter and Binder, "A Fast and Robust Method for Avoiding Self-Intersection",
/// Ray Tracing Gems, 2019.)
#[inline]
pub fn offset_ray_origin(p: Vec3A, n: Vec3A) -> Vec3A {
    #[cfg(target_arch = "x86_64")]
    if let Some(q) = offset_lanes(p, n) {
        return q;
    }
    offset_scalar(p, n)
}

const OFFSET_ORIGIN: f32 = 1.0 / 32.0;
const OFFSET_FLOAT_SCALE: f32 = 1.0 / 65536.0;
const OFFSET_INT_SCALE: f32 = 256.0;

/// [`offset_ray_origin`] one coordinate at a time.
#[inline]
fn offset_scalar(p: Vec3A, n: Vec3A) -> Vec3A {
    let offset = |p: f32, n: f32| -> f32 {
        if p.abs() < OFFSET_ORIGIN {
            p + OFFSET_FLOAT_SCALE * n
        } else {
            let of_i = (OFFSET_INT_SCALE * n) as i32;
            let of_i = if p < 0.0 { of_i.wrapping_neg() } else { of_i };
            f32::from_bits((p.to_bits() as i32).wrapping_add(of_i) as u32)
        }
    };
    Vec3A::new(offset(p.x, n.x), offset(p.y, n.y), offset(p.z, n.z))
}

/// [`offset_scalar`] in SSE2 lanes, the same bits per coordinate, or `None` where a scaled
/// normal component is out of `i32`'s range or not a number (`as` saturates those, the
/// lanes' truncation does not).
#[cfg(target_arch = "x86_64")]
#[inline]
fn offset_lanes(p: Vec3A, n: Vec3A) -> Option<Vec3A> {
    use safe_arch::*;
    let scaled = n * OFFSET_INT_SCALE;
    if scaled.abs().cmplt(Vec3A::splat(2_147_483_648.0)).bitmask() != 0b111 {
        return None;
    }
    let of_i = truncate_m128_to_m128i(m128(scaled.into()));
    let negative = cast_to_m128i_from_m128(m128(p.cmplt(Vec3A::ZERO).into()));
    // `-of_i` where p < 0: (x ^ m) - m negates the lanes whose mask m is all ones.
    let of_i = sub_i32_m128i(bitxor_m128i(of_i, negative), negative);
    let bits = add_i32_m128i(cast_to_m128i_from_m128(m128(p.into())), of_i);
    let far = Vec3A::from(cast_to_m128_from_m128i(bits).0);
    let near = p + OFFSET_FLOAT_SCALE * n;
    Some(Vec3A::select(
        p.abs().cmplt(Vec3A::splat(OFFSET_ORIGIN)),
        near,
        far,
    ))
}

/// A right-handed orthonormal basis `(t, b)` completing the unit vector `n`
/// (Duff et al., "Building an Orthonormal Basis, Revisited", JCGT 2017).
#[inline]
pub fn orthonormal_basis(n: Vec3A) -> (Vec3A, Vec3A) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3A::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3A::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// The eight corners of a box.
pub fn aabb_corners(b: &Aabb) -> [Vec3A; 8] {
    let (lo, hi) = (b.min, b.max);
    [
        Vec3A::new(lo.x, lo.y, lo.z),
        Vec3A::new(hi.x, lo.y, lo.z),
        Vec3A::new(lo.x, hi.y, lo.z),
        Vec3A::new(hi.x, hi.y, lo.z),
        Vec3A::new(lo.x, lo.y, hi.z),
        Vec3A::new(hi.x, lo.y, hi.z),
        Vec3A::new(lo.x, hi.y, hi.z),
        Vec3A::new(hi.x, hi.y, hi.z),
    ]
}

/// The world-space bounds of an object-space box under an affine map.
pub fn transform_aabb(m: &Affine3A, b: &Aabb) -> Aabb {
    // Arvo's method: per output axis, sum the min/max of each matrix column's contribution.
    let mut lo = m.translation;
    let mut hi = m.translation;
    let cols = [m.matrix3.x_axis, m.matrix3.y_axis, m.matrix3.z_axis];
    let (bmin, bmax) = (b.min.to_array(), b.max.to_array());
    for (i, col) in cols.iter().enumerate() {
        let a = *col * bmin[i];
        let c = *col * bmax[i];
        lo += a.min(c);
        hi += a.max(c);
    }
    Aabb::new(lo, hi)
}

/// `floor(x)`, exactly, without a libm call (baseline x86-64 has no rounding instruction,
/// and textures and noise floor coordinates per lookup).
#[inline]
pub fn floor(x: f32) -> f32 {
    // Large, infinite, NaN and zero (of either sign) values are their own floor.
    if x.is_nan() || x.abs() >= 8_388_608.0 || x == 0.0 {
        return x;
    }
    let t = x as i32 as f32;
    if t > x { t - 1.0 } else { t }
}

/// [`floor`] of each lane, in a few SSE2 instructions for all four: glam's floor (which
/// would turn `-0.0` into `0.0`) with zeros kept, so the same bits lane by lane (on
/// x86-64 NaNs included; elsewhere a NaN may come back quietened).
#[inline]
pub fn floor4(x: Vec4) -> Vec4 {
    Vec4::select(x.cmpeq(Vec4::ZERO), x, x.floor())
}

/// `(sin x, cos x)` from polynomials (Cephes' single-precision minimax coefficients)
/// after a three-part reduction by π/2: within 3e-7 of the true values for |x| ≤ 100
/// (samplers pass angles in [-π, 2π]; within 1e-6 out to ±10⁴, for textures).
///
/// The samplers call this per sample instead of libm's `sinf`/`cosf`: it is several
/// times faster, and it is plain arithmetic, so results do not depend on which variant
/// (FMA or not) the platform's libm picks at run time.
#[inline]
pub fn sin_cos(x: f32) -> (f32, f32) {
    const DP1: f32 = 1.570_312_5;
    const DP2: f32 = 4.837_513e-4;
    const DP3: f32 = 7.549_79e-8;
    // Nearest quadrant by truncation (a libm call otherwise on baseline x86-64); being off
    // by one at a tie only moves y just past ±π/4, where the polynomials still hold.
    let v = x * std::f32::consts::FRAC_2_PI;
    let j = (v + 0.5f32.copysign(v)) as i32 as f32;
    let y = ((x - j * DP1) - j * DP2) - j * DP3;
    let (s, c) = sin_cos_quarter(y);
    // Quadrant by bit operations (random angles would mispredict a branch).
    let q = j as i32 as u32;
    let swap = 0u32.wrapping_sub(q & 1);
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let s1 = (sb & !swap) | (cb & swap);
    let c1 = (cb & !swap) | ((sb ^ 0x8000_0000) & swap);
    let flip = (q & 2) << 30;
    (f32::from_bits(s1 ^ flip), f32::from_bits(c1 ^ flip))
}

/// `(sin y, cos y)` for |y| ≤ π/4 (a little beyond is fine): the polynomials alone, per
/// lane.
#[inline(always)]
pub fn sin_cos_quarter<F: crate::simd::F32Lanes>(y: F) -> (F, F) {
    let k = F::splat;
    let z = y * y;
    let s = ((k(-1.951_529_6e-4) * z + k(8.332_161e-3)) * z - k(1.666_665_5e-1)) * z * y + y;
    let c = ((k(2.443_315_7e-5) * z - k(1.388_731_6e-3)) * z + k(4.166_664_6e-2)) * z * z
        - k(0.5) * z
        + k(1.0);
    (s, c)
}

#[cfg(test)]
mod lanes3_tests {
    use super::*;

    /// The transposes put component `a` of vector `k` in lane `k` of row `a`, and back.
    #[test]
    fn lanes3_transpose_and_back() {
        let v: [Vec3A; 4] =
            std::array::from_fn(|k| Vec3A::new(k as f32 + 0.5, -(k as f32) * 3.0, 10.0 + k as f32));
        let l = to_lanes3(v);
        for (a, row) in l.iter().enumerate() {
            assert_eq!(row.to_array(), v.map(|v| v[a]), "row {a}");
        }
        assert_eq!(from_lanes3(l), v);
    }
}

#[cfg(test)]
mod sin_cos_tests {
    #[test]
    fn floor_is_exact() {
        let mut x = 1u32;
        for _ in 0..1_000_000 {
            x = crate::sampling::sampler::hash(x);
            // Any bit pattern: all magnitudes, both signs, infinities and NaNs.
            let v = f32::from_bits(x);
            let (a, b) = (super::floor(v), v.floor());
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "{v}"
            );
        }
        for v in [
            0.5f32,
            -0.5,
            1.0,
            -1.0,
            -0.0,
            0.0,
            8_388_607.5,
            -8_388_607.5,
            -1e-30,
        ] {
            assert_eq!(super::floor(v).to_bits(), v.floor().to_bits(), "{v}");
        }
    }

    #[test]
    fn the_cube_root_of_one_is_one() {
        // The curvature of differentials skips `cbrt` where a determinant is exactly 1,
        // which keeps the bits only because libm gives exactly 1 there.
        assert_eq!(1.0f32.cbrt().to_bits(), 1.0f32.to_bits());
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn offset_origins_are_the_same_bits_in_lanes() {
        use super::Vec3A;
        let mut x = 11u32;
        let mut next = || {
            x = crate::sampling::sampler::hash(x);
            x
        };
        let mut lanes = 0;
        for i in 0..200_000 {
            // Points of every magnitude and sign (and every bit pattern, now and then);
            // unit normals, and now and then any bits.
            let mut coord = || {
                let b = next();
                if i % 7 == 0 {
                    f32::from_bits(b)
                } else {
                    (b as i32 as f32) * 2f32.powi((b % 40) as i32 - 45)
                }
            };
            let p = Vec3A::new(coord(), coord(), coord());
            let n = if i % 5 == 0 {
                Vec3A::new(
                    f32::from_bits(next()),
                    f32::from_bits(next()),
                    f32::from_bits(next()),
                )
            } else {
                Vec3A::new(coord(), coord(), coord()).normalize_or_zero()
            };
            let want = super::offset_scalar(p, n).to_array().map(f32::to_bits);
            if let Some(got) = super::offset_lanes(p, n) {
                lanes += 1;
                assert_eq!(got.to_array().map(f32::to_bits), want, "{p} {n}");
            }
            let got = super::offset_ray_origin(p, n).to_array().map(f32::to_bits);
            assert_eq!(got, want, "{p} {n}");
        }
        // The lanes took every case but most of the normals of random bits (a fifth).
        assert!(lanes > 160_000, "{lanes}");
    }

    #[test]
    fn floor4_is_floor_in_every_lane() {
        let check = |v: [f32; 4]| {
            let got = super::floor4(super::Vec4::from_array(v)).to_array();
            for (g, x) in got.iter().zip(v) {
                // The same bits, NaNs included on x86-64 (both give back the NaN; other
                // targets' rounding instruction may quieten a signalling one).
                let want = super::floor(x);
                let nans = !cfg!(target_arch = "x86_64") && g.is_nan() && want.is_nan();
                assert!(g.to_bits() == want.to_bits() || nans, "{x}");
            }
        };
        let mut x = 7u32;
        for _ in 0..250_000 {
            let mut v = [0.0f32; 4];
            for lane in &mut v {
                x = crate::sampling::sampler::hash(x);
                *lane = f32::from_bits(x);
            }
            check(v);
        }
        let edges = [
            0.5f32,
            -0.5,
            -0.0,
            0.0,
            -1e-30,
            8_388_607.5,
            -8_388_607.5,
            8_388_608.0,
            -2_147_483_904.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        for w in edges.windows(4) {
            check([w[0], w[1], w[2], w[3]]);
        }
    }

    #[test]
    fn matches_f64_within_a_few_ulps() {
        let mut worst = 0.0f64;
        for i in -200_000..=200_000 {
            let x = i as f32 * 5e-4;
            let (s, c) = super::sin_cos(x);
            let (es, ec) = (x as f64).sin_cos();
            worst = worst.max((s as f64 - es).abs()).max((c as f64 - ec).abs());
        }
        assert!(worst < 3e-7, "worst error {worst}");
        // Texture arguments reach further: still within 1e-6 out to ±10⁴.
        let mut worst = 0.0f64;
        for i in -100_000..=100_000 {
            let x = i as f32 * 0.1 + 0.03;
            let es = (x as f64).sin();
            worst = worst.max((super::sin_cos(x).0 as f64 - es).abs());
        }
        assert!(worst < 1e-6, "worst error {worst}");
    }

    /// The quarter-circle polynomials at four lanes equal them at width 1.
    #[test]
    fn sin_cos_lanes_equal_width_1() {
        use super::sin_cos_quarter;
        use glam::Vec4;
        use std::f32::consts::FRAC_PI_4;
        let mut s = 7u32;
        let mut ys = vec![
            0.0,
            -0.0,
            FRAC_PI_4,
            -FRAC_PI_4,
            1e-30,
            f32::EPSILON,
            0.9,
            -0.9,
        ];
        ys.extend((0..40_000).map(|_| {
            s = crate::sampling::sampler::hash(s);
            (s >> 8) as f32 / (1u32 << 24) as f32 * 1.8 - 0.9
        }));
        for y in ys.chunks_exact(4) {
            let (s4, c4) = sin_cos_quarter(Vec4::from_slice(y));
            for (k, &y) in y.iter().enumerate() {
                let (s1, c1) = sin_cos_quarter(y);
                assert_eq!(
                    [s4[k].to_bits(), c4[k].to_bits()],
                    [s1.to_bits(), c1.to_bits()]
                );
            }
        }
    }
}
