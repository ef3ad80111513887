//! What the CPU can do, checked at run time, and the library's one module with `unsafe`
//! code.
//!
//! The crate is built for baseline x86-64 (SSE2: four-lane packets, `glam::Vec4`). Where
//! the CPU has AVX2, [`Geometry::intersect8`] and [`Geometry::occluded8`] trace eight
//! rays as one packet whose lanes are 256-bit registers (`Avx`, private to this module),
//! a mesh's single-ray walks ([`Mesh::intersect`], [`Mesh::occluder`]) test its
//! eight-wide nodes' boxes in them, and the camera rays of a batch and an area light's
//! sample loop (`with_u32x4`) run in a function compiled for AVX2, their sampler
//! scrambles in SSE4.1's and SSSE3's integer instructions. Two kinds of `unsafe` make
//! that possible, and both are sound for the same reason:
//!
//! - `intersect8_avx2`, `occluded8_avx2`, `mesh_nearest_from_avx2`,
//!   `mesh_occluder_from_avx2` and `with_u32x4_avx2` are compiled with
//!   `#[target_feature(enable = "avx2")]`, so Rust makes calling them `unsafe`: AVX2
//!   instructions on a CPU without AVX2 are undefined behaviour. They are called only
//!   after `is_x86_feature_detected!` said yes (to AVX2, SSE4.1 and SSSE3).
//! - `Avx`'s operations call AVX intrinsics from functions that are not themselves
//!   compiled for AVX (trait methods cannot be), so each call is `unsafe`. `Avx` is
//!   private to this module, and in it code at `Avx` is instantiated only by the four
//!   walks above (`intersect8_avx2` to `mesh_occluder_from_avx2`) and by the unit
//!   tests after the same check, so it runs only on CPUs with AVX2. Its methods are
//!   `#[inline(always)]`, so inside those functions each is a few instructions.
//!   `Avx::load` reads eight floats from a slice it has checked holds them.
//!   `U32x4Avx2`, four integer lanes that use SSE4.1's multiply-low and SSSE3's byte
//!   shuffle, is the same case: code at `U32x4Avx2` is instantiated only by
//!   `with_u32x4_avx2` (which runs a job's `run::<U32x4Avx2>`) and by the unit tests,
//!   and `detect` reports AVX2 only where SSE4.1 and SSSE3 are there too.
//!
//! Code that those five functions instantiate must not hold an `Avx` (or `U32x4Avx2`)
//! operation in a closure bound with `let`, nor in one given to arrays' `map` (which is
//! not always inlined): such a closure is compiled without AVX, so the intrinsics in it
//! may stay calls (unless the closure happens to be inlined first), and the spills
//! around them cost far more than their instruction count shows (one in the
//! small-frame packet test slowed eight-ray packets by about a fifth; `map` over a
//! packet's axes, a third). Use a nested `#[inline(always)]` function, a `match`,
//! [`crate::math::map3`], or a closure passed straight as an argument with
//! `#[inline(always)]` on it. CI (`.ci/check-intrinsics`) fails a release binary that
//! holds out-of-line AVX, SSE4.1 or SSSE3 intrinsics.
//!
//! Every operation is the exact IEEE operation the four-lane code does per lane (no
//! fused multiply-adds), so the AVX2 packets, the portable packets of four and single
//! rays find the same distances bit for bit, and a mesh's walk in AVX2 lanes visits the
//! nodes the portable walk does, in the same order. The integer lanes are exact. The
//! float code of `with_u32x4`'s jobs (camera rays, light samples, shading of an area
//! light's samples) is compiled for AVX2 too, and gives the same bits: AVX2 does not
//! enable FMA, and Rust never fuses a multiply and an add on its own.
//! `KINESCOPE_SIMD=portable` in the environment turns the AVX2 version off (for
//! comparisons); the tests run both.
#![allow(unsafe_code)]

use std::sync::OnceLock;

use glam::Vec3A;

use crate::accel::{Geometry, SceneHit};
use crate::geometry::Mesh;
use crate::math::Ray;
use crate::sampling::lanes::{Lanes4, U32x4};
use crate::simd::Pair;

/// The packet width the CPU offers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simd {
    /// 128-bit SSE2 registers (every x86-64 CPU), or whatever the target has.
    Portable,
    /// 256-bit AVX2 registers.
    Avx2,
}

impl Simd {
    /// Its name, as `kinescope bench` reports it.
    pub fn name(self) -> &'static str {
        match self {
            Simd::Portable => "portable",
            Simd::Avx2 => "avx2",
        }
    }
}

/// What this CPU offers (checked once), unless `KINESCOPE_SIMD=portable`.
pub fn simd() -> Simd {
    static SIMD: OnceLock<Simd> = OnceLock::new();
    *SIMD.get_or_init(|| {
        if std::env::var_os("KINESCOPE_SIMD").is_some_and(|v| v == "portable") {
            return Simd::Portable;
        }
        detect()
    })
}

#[cfg(target_arch = "x86_64")]
fn detect() -> Simd {
    use std::arch::is_x86_feature_detected as has;
    // AVX2 implies SSE4.1 and SSSE3 (which `with_u32x4`'s lanes use); checked anyway.
    if has!("avx2") && has!("sse4.1") && has!("ssse3") {
        Simd::Avx2
    } else {
        Simd::Portable
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn detect() -> Simd {
    Simd::Portable
}

/// The nearest hits of eight rays, in the version `simd` names where the CPU has it
/// (else the portable one): one eight-lane packet with AVX2, two packets of four
/// without.
pub fn intersect8_with(simd: Simd, geom: &Geometry, rays: &[Ray; 8]) -> [Option<SceneHit>; 8] {
    #[cfg(target_arch = "x86_64")]
    if simd == Simd::Avx2 && detect() == Simd::Avx2 {
        // SAFETY: `detect` found AVX2 on this CPU, all `intersect8_avx2` needs.
        return unsafe { intersect8_avx2(geom, rays) };
    }
    let _ = simd;
    let half = |k: usize| -> [Ray; 4] { std::array::from_fn(|i| rays[4 * k + i]) };
    let (a, b) = (geom.intersect4(&half(0)), geom.intersect4(&half(1)));
    std::array::from_fn(|i| if i < 4 { a[i] } else { b[i - 4] })
}

/// [`intersect8_with`] in the best version this CPU offers ([`simd`]).
#[inline]
pub fn intersect8(geom: &Geometry, rays: &[Ray; 8]) -> [Option<SceneHit>; 8] {
    intersect8_with(simd(), geom, rays)
}

/// Which of eight shadow rays something opaque blocks (bit k for ray k), in the version
/// `simd` names where the CPU has it: one eight-lane packet with AVX2, two packets of
/// four without (see [`Geometry::occluded8`]).
pub fn occluded8_with(simd: Simd, geom: &Geometry, rays: &[Ray; 8]) -> u32 {
    #[cfg(target_arch = "x86_64")]
    if simd == Simd::Avx2 && detect() == Simd::Avx2 {
        // SAFETY: `detect` found AVX2 on this CPU, all `occluded8_avx2` needs.
        return unsafe { occluded8_avx2(geom, rays) };
    }
    let _ = simd;
    let half = |k: usize| -> [Ray; 4] { std::array::from_fn(|i| rays[4 * k + i]) };
    geom.occluded4(&half(0)) | geom.occluded4(&half(1)) << 4
}

/// [`occluded8_with`] in the best version this CPU offers ([`simd`]).
#[inline]
pub fn occluded8(geom: &Geometry, rays: &[Ray; 8]) -> u32 {
    occluded8_with(simd(), geom, rays)
}

/// [`Mesh::nearest_from`] (from node 0 for [`Mesh::intersect`], from a packet's subtree
/// for one of its rays): the walk in AVX2 lanes where [`simd`] says so, else in
/// [`Pair`]s.
#[inline]
pub(crate) fn mesh_nearest_from(
    mesh: &Mesh,
    start: u32,
    o: Vec3A,
    d: Vec3A,
    t_max: f32,
) -> Option<(f32, u32)> {
    #[cfg(target_arch = "x86_64")]
    if simd() == Simd::Avx2 {
        // SAFETY: `simd` says AVX2 only where `detect` found it on this CPU.
        return unsafe { mesh_nearest_from_avx2(mesh, start, o, d, t_max) };
    }
    mesh.nearest_from::<Pair>(start, o, d, t_max)
}

/// [`Mesh::occluder_from`] (for [`Mesh::occluder`] too), as [`mesh_nearest_from`]
/// chooses.
#[inline]
pub(crate) fn mesh_occluder_from(
    mesh: &Mesh,
    start: u32,
    o: Vec3A,
    d: Vec3A,
    t_max: f32,
) -> Option<u32> {
    #[cfg(target_arch = "x86_64")]
    if simd() == Simd::Avx2 {
        // SAFETY: as in `mesh_nearest_from`.
        return unsafe { mesh_occluder_from_avx2(mesh, start, o, d, t_max) };
    }
    mesh.occluder_from::<Pair>(start, o, d, t_max)
}

/// Work over four `u32` lanes that [`with_u32x4`] runs in the best form of them the CPU
/// has (the camera rays of a batch, an area light's sample loop): `run` is written once,
/// over the lane type `L`, and gets its lanes from [`U32x4`] values by `L::from`. It
/// must be `#[inline(always)]`, so that it is compiled inside the AVX2 function that
/// calls it.
pub(crate) trait OnU32x4 {
    /// What the work returns.
    type Out;

    /// Does the work with lanes of type `L`.
    fn run<L: Lanes4>(self) -> Self::Out;
}

/// Runs `job` in a function compiled for AVX2, with four `u32` lanes in SSE4.1's and
/// SSSE3's instructions (a multiply-low and a byte shuffle, for which SSE2 needs about
/// six and twenty instructions), where [`simd`] says AVX2; else with [`U32x4`]'s SSE2
/// form. Integer arithmetic is exact, so both give the same bits.
#[inline]
pub(crate) fn with_u32x4<J: OnU32x4>(job: J) -> J::Out {
    #[cfg(target_arch = "x86_64")]
    if simd() == Simd::Avx2 {
        // SAFETY: `simd` says AVX2 only where `detect` found it on this CPU.
        return unsafe { with_u32x4_avx2(job) };
    }
    job.run::<U32x4>()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn with_u32x4_avx2<J: OnU32x4>(job: J) -> J::Out {
    job.run::<avx::U32x4Avx2>()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn mesh_nearest_from_avx2(
    mesh: &Mesh,
    start: u32,
    o: Vec3A,
    d: Vec3A,
    t_max: f32,
) -> Option<(f32, u32)> {
    mesh.nearest_from::<avx::Avx>(start, o, d, t_max)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn mesh_occluder_from_avx2(mesh: &Mesh, start: u32, o: Vec3A, d: Vec3A, t_max: f32) -> Option<u32> {
    mesh.occluder_from::<avx::Avx>(start, o, d, t_max)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn occluded8_avx2(geom: &Geometry, rays: &[Ray; 8]) -> u32 {
    geom.occluded_wide::<avx::Avx, 8>(rays)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn intersect8_avx2(geom: &Geometry, rays: &[Ray; 8]) -> [Option<SceneHit>; 8] {
    geom.intersect_wide::<avx::Avx, 8>(rays)
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use crate::simd::Wide;
    use glam::Vec4;
    use std::arch::x86_64::*;

    /// Eight `f32` lanes in one AVX register. Made and used only inside the four AVX2
    /// walks (see the module's safety note).
    #[derive(Clone, Copy, Debug)]
    pub(super) struct Avx(__m256);

    impl Avx {
        #[inline(always)]
        fn lanes(self) -> [f32; 8] {
            // SAFETY: `__m256` and `[f32; 8]` have the same size, and every bit
            // pattern is valid for both.
            unsafe { std::mem::transmute::<__m256, [f32; 8]>(self.0) }
        }

        #[inline(always)]
        fn bits<const P: i32>(self, o: Avx) -> u32 {
            // SAFETY: AVX is present where `Avx` exists (the module's note).
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<P>(self.0, o.0)) as u32 }
        }
    }

    /// Four `u32` lanes in an SSE register, operated on with SSE4.1's multiply-low and
    /// SSSE3's byte shuffle as well as SSE2 (no AVX2 instruction: the name says where
    /// it runs). Made and used only inside `with_u32x4_avx2` (and the unit tests, after
    /// the same check).
    #[derive(Clone, Copy, Debug)]
    pub(super) struct U32x4Avx2(__m128i);

    impl From<crate::sampling::lanes::U32x4> for U32x4Avx2 {
        #[inline(always)]
        fn from(v: crate::sampling::lanes::U32x4) -> U32x4Avx2 {
            let [a, b, c, d] = v.to_array().map(|x| x as i32);
            // SAFETY: SSE2 is part of every x86-64 CPU.
            U32x4Avx2(unsafe { _mm_setr_epi32(a, b, c, d) })
        }
    }

    impl U32x4Avx2 {
        /// The lanes.
        #[cfg(test)]
        pub(super) fn to_array(self) -> [u32; 4] {
            // SAFETY: `__m128i` and `[u32; 4]` have the same size, and every bit pattern
            // is valid for both.
            unsafe { std::mem::transmute::<__m128i, [u32; 4]>(self.0) }
        }
    }

    /// `impl $trait for $ty` by the intrinsic `$f` on the wrapped registers.
    macro_rules! lane_op {
        ($ty:ident, $trait:ident, $method:ident, $f:ident) => {
            impl std::ops::$trait for $ty {
                type Output = $ty;
                #[inline(always)]
                fn $method(self, o: $ty) -> $ty {
                    // SAFETY: the instruction set of `$f` is present where `$ty` exists
                    // (SSE2 on every x86-64 CPU; AVX: the module's note).
                    $ty(unsafe { $f(self.0, o.0) })
                }
            }
        };
    }
    lane_op!(U32x4Avx2, BitXor, bitxor, _mm_xor_si128);
    lane_op!(U32x4Avx2, BitAnd, bitand, _mm_and_si128);
    lane_op!(U32x4Avx2, BitOr, bitor, _mm_or_si128);

    // SAFETY (every block below): SSE2 is part of every x86-64 CPU, and SSE4.1 and
    // SSSE3 are present where `U32x4Avx2` exists (the module's note).
    impl crate::simd::U32Lanes for U32x4Avx2 {
        type Float = Vec4;

        #[inline(always)]
        fn splat(v: u32) -> U32x4Avx2 {
            U32x4Avx2(unsafe { _mm_set1_epi32(v as i32) })
        }

        #[inline(always)]
        fn wrapping_add(self, o: U32x4Avx2) -> U32x4Avx2 {
            U32x4Avx2(unsafe { _mm_add_epi32(self.0, o.0) })
        }

        #[inline(always)]
        fn mul_lo(self, c: u32) -> U32x4Avx2 {
            U32x4Avx2(unsafe { _mm_mullo_epi32(self.0, _mm_set1_epi32(c as i32)) })
        }

        #[inline(always)]
        fn shl<const N: i32>(self) -> U32x4Avx2 {
            U32x4Avx2(unsafe { _mm_slli_epi32::<N>(self.0) })
        }

        #[inline(always)]
        fn shr<const N: i32>(self) -> U32x4Avx2 {
            U32x4Avx2(unsafe { _mm_srli_epi32::<N>(self.0) })
        }

        /// Nibbles reversed by a byte-shuffle lookup, then bytes reordered (as
        /// `U32x4`'s SSSE3 form).
        #[inline(always)]
        fn reverse_bits(self) -> U32x4Avx2 {
            unsafe {
                let rev_nibble = _mm_setr_epi8(
                    0x0, 0x8, 0x4, 0xc, 0x2, 0xa, 0x6, 0xe, 0x1, 0x9, 0x5, 0xd, 0x3, 0xb, 0x7, 0xf,
                );
                let order = _mm_setr_epi8(3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12);
                let nibbles = _mm_set1_epi32(0x0f0f_0f0f);
                let lo = _mm_and_si128(self.0, nibbles);
                let hi = _mm_and_si128(_mm_srli_epi32::<4>(self.0), nibbles);
                let bytes = _mm_or_si128(
                    _mm_slli_epi16::<4>(_mm_shuffle_epi8(rev_nibble, lo)),
                    _mm_shuffle_epi8(rev_nibble, hi),
                );
                U32x4Avx2(_mm_shuffle_epi8(bytes, order))
            }
        }

        #[inline(always)]
        fn to_f32_exact(self) -> Vec4 {
            Vec4::from(unsafe { _mm_cvtepi32_ps(self.0) })
        }
    }

    lane_op!(Avx, Add, add, _mm256_add_ps);
    lane_op!(Avx, Sub, sub, _mm256_sub_ps);
    lane_op!(Avx, Mul, mul, _mm256_mul_ps);
    lane_op!(Avx, Div, div, _mm256_div_ps);

    // SAFETY (every block below): AVX and AVX2 are present where `Avx` exists (the
    // module's note).
    impl Wide for Avx {
        const LANES: usize = 8;

        #[inline(always)]
        fn splat(v: f32) -> Avx {
            Avx(unsafe { _mm256_set1_ps(v) })
        }

        #[inline(always)]
        fn load(s: &[f32]) -> Avx {
            let s: &[f32; 8] = s[..8].try_into().expect("eight lanes");
            // SAFETY: `s` holds eight floats; the load needs no alignment.
            Avx(unsafe { _mm256_loadu_ps(s.as_ptr()) })
        }

        #[inline(always)]
        fn gather(f: impl Fn(usize) -> f32) -> Avx {
            let a: [f32; 8] = std::array::from_fn(f);
            // SAFETY: as in `lanes`.
            Avx(unsafe { std::mem::transmute::<[f32; 8], __m256>(a) })
        }

        #[inline(always)]
        fn lane(&self, k: usize) -> f32 {
            self.lanes()[k]
        }

        #[inline(always)]
        fn set_lane(&mut self, k: usize, v: f32) {
            let mut a = self.lanes();
            a[k] = v;
            // SAFETY: as in `lanes`.
            self.0 = unsafe { std::mem::transmute::<[f32; 8], __m256>(a) };
        }

        #[inline(always)]
        fn min(self, o: Avx) -> Avx {
            // `minps`: `o` where either is NaN, as SSE's (and `Vec4::min`).
            Avx(unsafe { _mm256_min_ps(self.0, o.0) })
        }

        #[inline(always)]
        fn max(self, o: Avx) -> Avx {
            Avx(unsafe { _mm256_max_ps(self.0, o.0) })
        }

        #[inline(always)]
        fn abs(self) -> Avx {
            Avx(unsafe { _mm256_andnot_ps(_mm256_set1_ps(-0.0), self.0) })
        }

        #[inline(always)]
        fn le(self, o: Avx) -> u32 {
            self.bits::<_CMP_LE_OQ>(o)
        }

        #[inline(always)]
        fn lt(self, o: Avx) -> u32 {
            self.bits::<_CMP_LT_OQ>(o)
        }

        #[inline(always)]
        fn gt(self, o: Avx) -> u32 {
            self.bits::<_CMP_GT_OQ>(o)
        }

        #[inline(always)]
        fn negative(self) -> u32 {
            unsafe { _mm256_movemask_ps(self.0) as u32 }
        }

        #[inline(always)]
        fn finite(self) -> u32 {
            // glam's `is_finite_mask`: |x| < infinity.
            self.abs().lt(Avx::splat(f32::INFINITY))
        }

        #[inline(always)]
        fn select(bits: u32, a: Avx, b: Avx) -> Avx {
            unsafe {
                let lane_bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
                let m = _mm256_and_si256(_mm256_set1_epi32(bits as i32), lane_bit);
                let m = _mm256_cmpeq_epi32(m, lane_bit);
                Avx(_mm256_blendv_ps(b.0, a.0, _mm256_castsi256_ps(m)))
            }
        }

        #[inline(always)]
        fn min_of(self, bits: u32) -> f32 {
            // As `Vec4::min_element` on each half (the same lanes pairwise), then the
            // smaller of the two.
            let m = Avx::select(bits, self, Avx::splat(f32::INFINITY));
            unsafe {
                let lo = Vec4::from(_mm256_castps256_ps128(m.0));
                let hi = Vec4::from(_mm256_extractf128_ps::<1>(m.0));
                lo.min(hi).min_element()
            }
        }
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::avx::Avx;
    use super::*;
    use crate::geometry::LocalHit;
    use crate::simd::{U32Lanes, Wide};
    use glam::Vec4;

    /// Every lane operation of the AVX2 lanes gives, lane by lane, the bits of the
    /// four-lane (SSE2) one on each half, special values included (any NaN for a NaN).
    #[test]
    fn avx_lanes_equal_sse_lanes() {
        if detect() != Simd::Avx2 {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.5,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
            f32::MIN_POSITIVE / 4.0,
            3.0e38,
            -7.25,
            0.1,
        ];
        let mut rng = fastrand::Rng::with_seed(0x2545_f491);
        let mut next = || special[rng.usize(..special.len())];
        // Bits, NaNs as one NaN (the compiler may swap an addition's operands, which
        // picks the other NaN's sign and payload: Rust does not specify them).
        let canon = |x: f32| {
            if x.is_nan() {
                f32::NAN.to_bits()
            } else {
                x.to_bits()
            }
        };
        let bits = |v: Vec4| v.to_array().map(canon);
        for round in 0..4096u32 {
            let (a, b): ([f32; 8], [f32; 8]) = (
                std::array::from_fn(|_| next()),
                std::array::from_fn(|_| next()),
            );
            // Every lane mask, in turn.
            let mask = round & 0xff;
            let (x, y) = (Avx::gather(|k| a[k]), Avx::gather(|k| b[k]));
            let half = |v: &[f32; 8], h: usize| Vec4::gather(|k| v[4 * h + k]);
            let lanes = |v: Avx| -> [u32; 8] { std::array::from_fn(|k| canon(v.lane(k))) };
            assert_eq!(lanes(Avx::load(&a)), lanes(x));
            assert_eq!(lanes_of(Pair::load(&a)), lanes(x));
            assert_eq!(lanes_of(Pair::gather(|k| a[k])), lanes(x));
            let pair = |f: &dyn Fn(Vec4, Vec4) -> Vec4| -> [u32; 8] {
                let (lo, hi) = (f(half(&a, 0), half(&b, 0)), f(half(&a, 1), half(&b, 1)));
                std::array::from_fn(|k| if k < 4 { bits(lo)[k] } else { bits(hi)[k - 4] })
            };
            let pair_bits = |f: &dyn Fn(Vec4, Vec4) -> u32| -> u32 {
                f(half(&a, 0), half(&b, 0)) | f(half(&a, 1), half(&b, 1)) << 4
            };
            assert_eq!(lanes(x + y), pair(&|p, q| p + q));
            assert_eq!(lanes(x - y), pair(&|p, q| p - q));
            assert_eq!(lanes(x * y), pair(&|p, q| p * q));
            assert_eq!(lanes(x / y), pair(&|p, q| p / q));
            assert_eq!(lanes(x.min(y)), pair(&|p, q| Wide::min(p, q)));
            assert_eq!(lanes(x.max(y)), pair(&|p, q| Wide::max(p, q)));
            assert_eq!(lanes(x.abs()), pair(&|p, _| Wide::abs(p)));
            assert_eq!(x.le(y), pair_bits(&|p, q| p.le(q)));
            assert_eq!(x.lt(y), pair_bits(&|p, q| p.lt(q)));
            assert_eq!(x.gt(y), pair_bits(&|p, q| p.gt(q)));
            assert_eq!(x.negative(), pair_bits(&|p, _| p.negative()));
            assert_eq!(x.finite(), pair_bits(&|p, _| p.finite()));
            let (lo_mask, hi_mask) = (mask & 0xf, mask >> 4);
            let selected: [u32; 8] = {
                let (lo, hi) = (
                    <Vec4 as Wide>::select(lo_mask, half(&a, 0), half(&b, 0)),
                    <Vec4 as Wide>::select(hi_mask, half(&a, 1), half(&b, 1)),
                );
                std::array::from_fn(|k| if k < 4 { bits(lo)[k] } else { bits(hi)[k - 4] })
            };
            assert_eq!(lanes(Avx::select(mask, x, y)), selected);
            // The portable eight lanes, likewise.
            let (p, q) = (Pair::load(&a), Pair::load(&b));
            assert_eq!(lanes_of(p - q), lanes(x - y));
            assert_eq!(lanes_of(p * q), lanes(x * y));
            assert_eq!(lanes_of(Wide::min(p, q)), lanes(x.min(y)));
            assert_eq!(lanes_of(Wide::max(p, q)), lanes(x.max(y)));
            assert_eq!(p.le(q), x.le(y));
            assert_eq!(p.lt(q), x.lt(y));
            assert_eq!(p.gt(q), x.gt(y));
            assert_eq!(p.negative(), x.negative());
            assert_eq!(p.finite(), x.finite());
            assert_eq!(lanes_of(Pair::select(mask, p, q)), selected);
            // The smallest selected lane (NaN lanes aside; either zero of ±0).
            let clean: [f32; 8] = a.map(|v| if v.is_nan() { 2.0 } else { v });
            let m = Avx::gather(|k| clean[k]).min_of(mask);
            let expect = (0..8)
                .filter(|k| mask & (1 << k) != 0)
                .map(|k| clean[k])
                .fold(f32::INFINITY, f32::min);
            assert_eq!(m, expect, "{clean:?} {mask:#x}");
        }
    }

    /// The lanes of a [`Pair`], NaNs as one NaN.
    fn lanes_of(v: Pair) -> [u32; 8] {
        std::array::from_fn(|k| {
            let x = v.lane(k);
            if x.is_nan() {
                f32::NAN.to_bits()
            } else {
                x.to_bits()
            }
        })
    }

    /// Every primitive of the AVX2-era integer lanes gives the bits of plain `u32`
    /// arithmetic lane by lane, on random lanes and edge patterns (zero, all ones, single
    /// bits, the top of the range).
    #[test]
    fn integer_lanes_equal_scalar_arithmetic() {
        use super::avx::U32x4Avx2;
        if detect() != Simd::Avx2 {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        for (v, s) in crate::sampling::sampler::tests::lane_patterns(100_000) {
            let x = U32x4Avx2::from(U32x4::new(v));
            let each = |f: &dyn Fn(u32) -> u32| v.map(f);
            assert_eq!(x.to_array(), v);
            assert_eq!(U32x4Avx2::splat(s).to_array(), [s; 4]);
            assert_eq!(x.reverse_bits().to_array(), each(&|a| a.reverse_bits()));
            assert_eq!(x.mul_lo(s | 1).to_array(), each(&|a| a.wrapping_mul(s | 1)));
            assert_eq!(x.mul_lo(s).to_array(), each(&|a| a.wrapping_mul(s)));
            let sum = x.wrapping_add(U32x4Avx2::splat(s));
            assert_eq!(sum.to_array(), each(&|a| a.wrapping_add(s)));
            assert_eq!((x ^ U32x4Avx2::splat(s)).to_array(), each(&|a| a ^ s));
            assert_eq!((x & U32x4Avx2::splat(s)).to_array(), each(&|a| a & s));
            assert_eq!((x | U32x4Avx2::splat(s)).to_array(), each(&|a| a | s));
            assert_eq!(x.shl::<6>().to_array(), each(&|a| a << 6));
            assert_eq!(x.shr::<15>().to_array(), each(&|a| a >> 15));
            let small = x.shr::<8>().to_f32_exact().to_array().map(f32::to_bits);
            assert_eq!(small, each(&|a| ((a >> 8) as f32).to_bits()));
        }
    }

    /// The camera's sample points (the scrambled Sobol points of four pixels' pairs of
    /// dimensions) are the same bits in the AVX2-era lanes as in the SSE2 ones, for
    /// many pixels, dimensions and sample indices: what the renderer draws does not
    /// depend on which form `with_u32x4` picks.
    #[test]
    fn sample_points_equal_in_both_lane_forms() {
        use super::avx::U32x4Avx2;
        use crate::sampling::sampler::{Dimension4, Sampler};
        if detect() != Simd::Avx2 {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let bits = |p: crate::sampling::lanes::Points4| {
            (
                p.x.to_array().map(f32::to_bits),
                p.y.to_array().map(f32::to_bits),
            )
        };
        for y in 0..40 {
            let keys = Sampler::pixel_keys4(7 + y as u64, y, [4 * y, 4 * y + 1, 4 * y + 2, 9], y);
            for dim in 0..3 {
                let sse2 = Dimension4::of_pixels(keys, dim);
                let avx = sse2.to_lanes::<U32x4Avx2>();
                for i in (0..300).chain([u32::MAX - 1, u32::MAX, 1 << 20]) {
                    assert_eq!(
                        bits(avx.points(i)),
                        bits(sse2.points(i)),
                        "row {y} dim {dim} sample {i}"
                    );
                }
            }
        }
    }

    /// An area light's sample sets (blocks of a power of two and shuffled sets of other
    /// counts) give the same points in the AVX2-era lanes as in the SSE2 ones and as one
    /// point at a time, and a job run through `with_u32x4_avx2` returns what it returns
    /// at the SSE2 lanes.
    #[test]
    fn sample_sets_and_jobs_equal_in_both_lane_forms() {
        use super::avx::U32x4Avx2;
        use crate::sampling::lanes::Points4;
        use crate::sampling::sampler::{Dimension, SampleSet};
        if detect() != Simd::Avx2 {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let bits = |p: Points4| {
            (
                p.x.to_array().map(f32::to_bits),
                p.y.to_array().map(f32::to_bits),
            )
        };
        struct Points(SampleSet, u32);
        impl OnU32x4 for Points {
            type Out = Points4;
            #[inline(always)]
            fn run<L: Lanes4>(self) -> Points4 {
                self.0.points4_in::<L>(self.1)
            }
        }
        for seed in 0..30u32 {
            for count in [4, 12, 64, 9, 7, 256] {
                for index in [0, 1, 5, 63, 1000] {
                    let set = Dimension::new(seed.wrapping_mul(0x9e37_79b9), 4).set(index, count);
                    for j in (0..count.saturating_sub(3)).step_by(4) {
                        let sse2 = set.points4(j);
                        let avx = set.points4_in::<U32x4Avx2>(j);
                        assert_eq!(bits(avx), bits(sse2), "seed {seed} count {count} j {j}");
                        for k in 0..4 {
                            let one = set.point(j + k as u32).to_array().map(f32::to_bits);
                            assert_eq!(sse2.get(k).to_array().map(f32::to_bits), one);
                        }
                        // SAFETY: `detect` found AVX2.
                        let job = unsafe { with_u32x4_avx2(Points(set, j)) };
                        assert_eq!(bits(job), bits(Points(set, j).run::<U32x4>()));
                    }
                }
            }
        }
    }

    /// A mesh's single-ray walks in AVX2 lanes and in [`Pair`]s find the same nearest
    /// hits (distance, triangle and barycentrics, to the bit) and the same occluders,
    /// for rays from outside and inside, hitting and missing, long and short: the
    /// node's lanes differ, the walk does not.
    #[test]
    fn mesh_walks_agree_in_both_lane_types() {
        if detect() != Simd::Avx2 {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let data = crate::geometry::generate::icosphere(4);
        let mesh = Mesh::new(data.positions, data.normals, data.uvs, data.triangles).unwrap();
        let mut rng = fastrand::Rng::with_seed(0x9e37_79b9);
        let mut unit = || rng.f32();
        let mut point = |r: f32| Vec3A::new(unit() - 0.5, unit() - 0.5, unit() - 0.5) * 2.0 * r;
        let (mut hits, mut blocked) = (0, 0);
        for i in 0..20_000 {
            // From outside towards a point near the sphere, or from inside it.
            let o = if i % 4 == 3 { point(0.5) } else { point(3.0) };
            let d = point(1.2) - o;
            let t_max = if i % 5 == 0 { 0.5 } else { f32::INFINITY };
            let record = |h: Option<(f32, u32)>| h.map(|(t, tri)| mesh.hit_record(tri, o, d, t));
            let portable = record(mesh.nearest_from::<Pair>(0, o, d, t_max));
            // SAFETY: `detect` found AVX2.
            let avx = record(unsafe { mesh_nearest_from_avx2(&mesh, 0, o, d, t_max) });
            let bits = |h: Option<LocalHit>| h.map(|h| [h.t, h.b1, h.b2].map(f32::to_bits));
            assert_eq!(bits(avx), bits(portable), "ray {i}");
            assert_eq!(avx.map(|h| h.sub), portable.map(|h| h.sub), "ray {i}");
            hits += portable.is_some() as u32;
            let portable = mesh.occluder_from::<Pair>(0, o, d, t_max);
            // SAFETY: as above.
            let avx = unsafe { mesh_occluder_from_avx2(&mesh, 0, o, d, t_max) };
            assert_eq!(avx, portable, "ray {i}");
            blocked += portable.is_some() as u32;
        }
        assert!(hits > 5_000 && hits < 19_000, "{hits} hits");
        assert_eq!(blocked, hits, "a shadow ray is blocked where a ray hits");
    }
}
