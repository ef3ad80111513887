//! The lane traits that SIMD kernels are written over, once for every width (as Embree's
//! `vuint4`/`vfloat4` overload operators so that each kernel is one template): a kernel
//! is a generic function over [`U32Lanes`] or [`F32Lanes`], and the scalar and the
//! four-lane code are its instantiations at `u32`/`f32` and at
//! [`U32x4`](crate::sampling::lanes::U32x4)/[`Vec4`].
//!
//! Every operation is exact (integer arithmetic modulo 2³², or one IEEE float operation
//! per lane, never fused), so an instantiation at four lanes gives, lane by lane, the bits
//! of four calls at width 1: there is one operation order, the kernel's. Kernels are
//! `#[inline(always)]`, so each instantiation compiles to the code a hand-written twin
//! would. This module is below everything but the bare types: it names no other module.

use glam::{BVec4A, Vec4};
use std::ops::{Add, BitAnd, BitOr, BitXor, Div, Mul, Sub};

/// One or more `u32` lanes: plain `u32` (width 1) or a SIMD type. Bitwise operators work
/// per lane; arithmetic is modulo 2³² per lane.
pub trait U32Lanes:
    Copy + BitXor<Output = Self> + BitAnd<Output = Self> + BitOr<Output = Self>
{
    /// The float lanes of the same width.
    type Float: F32Lanes;

    /// `v` in every lane.
    fn splat(v: u32) -> Self;

    /// Addition modulo 2³² per lane.
    fn wrapping_add(self, o: Self) -> Self;

    /// `self * c` modulo 2³² per lane.
    fn mul_lo(self, c: u32) -> Self;

    /// Shift left by `N` (below 32) per lane.
    fn shl<const N: i32>(self) -> Self;

    /// Logical shift right by `N` (below 32) per lane.
    fn shr<const N: i32>(self) -> Self;

    /// `u32::reverse_bits` per lane.
    fn reverse_bits(self) -> Self;

    /// Each lane as a float, for lanes below 2²⁴ (exactly representable; larger lanes
    /// convert differently per width).
    fn to_f32_exact(self) -> Self::Float;
}

/// One or more `f32` lanes: plain `f32` (width 1) or [`Vec4`]. Arithmetic operators are
/// one IEEE operation per lane.
pub trait F32Lanes:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// A per-lane condition (`bool` at width 1).
    type Mask: Copy;

    /// `v` in every lane.
    fn splat(v: f32) -> Self;

    /// `|self|` per lane (the sign bit cleared).
    fn abs(self) -> Self;

    /// The correctly rounded square root per lane.
    fn sqrt(self) -> Self;

    /// `self > o` per lane.
    fn gt(self, o: Self) -> Self::Mask;

    /// `self == o` per lane.
    fn eq(self, o: Self) -> Self::Mask;

    /// Per lane: `a` where `m` holds, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;

    /// `f` of each lane.
    fn map(self, f: impl Fn(f32) -> f32) -> Self;
}

impl U32Lanes for u32 {
    type Float = f32;

    #[inline(always)]
    fn splat(v: u32) -> u32 {
        v
    }

    #[inline(always)]
    fn wrapping_add(self, o: u32) -> u32 {
        u32::wrapping_add(self, o)
    }

    #[inline(always)]
    fn mul_lo(self, c: u32) -> u32 {
        self.wrapping_mul(c)
    }

    #[inline(always)]
    fn shl<const N: i32>(self) -> u32 {
        self << N
    }

    #[inline(always)]
    fn shr<const N: i32>(self) -> u32 {
        self >> N
    }

    #[inline(always)]
    fn reverse_bits(self) -> u32 {
        u32::reverse_bits(self)
    }

    #[inline(always)]
    fn to_f32_exact(self) -> f32 {
        self as f32
    }
}

impl F32Lanes for f32 {
    type Mask = bool;

    #[inline(always)]
    fn splat(v: f32) -> f32 {
        v
    }

    #[inline(always)]
    fn abs(self) -> f32 {
        f32::abs(self)
    }

    #[inline(always)]
    fn sqrt(self) -> f32 {
        f32::sqrt(self)
    }

    #[inline(always)]
    fn gt(self, o: f32) -> bool {
        self > o
    }

    #[inline(always)]
    fn eq(self, o: f32) -> bool {
        self == o
    }

    #[inline(always)]
    fn select(m: bool, a: f32, b: f32) -> f32 {
        if m { a } else { b }
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f32) -> f32) -> f32 {
        f(self)
    }
}

impl F32Lanes for Vec4 {
    type Mask = BVec4A;

    #[inline(always)]
    fn splat(v: f32) -> Vec4 {
        Vec4::splat(v)
    }

    #[inline(always)]
    fn abs(self) -> Vec4 {
        Vec4::abs(self)
    }

    #[inline(always)]
    fn sqrt(self) -> Vec4 {
        Vec4::sqrt(self)
    }

    #[inline(always)]
    fn gt(self, o: Vec4) -> BVec4A {
        self.cmpgt(o)
    }

    #[inline(always)]
    fn eq(self, o: Vec4) -> BVec4A {
        self.cmpeq(o)
    }

    #[inline(always)]
    fn select(m: BVec4A, a: Vec4, b: Vec4) -> Vec4 {
        Vec4::select(m, a, b)
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f32) -> f32) -> Vec4 {
        Vec4::new(f(self.x), f(self.y), f(self.z), f(self.w))
    }
}

/// The float lanes of a ray packet, one ray per lane: [`Vec4`] (four rays, SSE2) or
/// eight rays in one AVX2 register (`crate::cpu`). Packet kernels (the slab test, the triangle test) are written once
/// over this trait. As with [`F32Lanes`], every operation is one exact IEEE operation per
/// lane, so each lane of an eight-ray packet computes the bits a four-ray packet (and a
/// single ray) computes; comparisons give lane bits (bit k for lane k).
pub trait Wide:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// How many lanes.
    const LANES: usize;
    /// All lanes' bits.
    const ALL: u32 = (1 << Self::LANES) - 1;

    /// `v` in every lane.
    fn splat(v: f32) -> Self;

    /// Lanes `s[0..LANES]`.
    ///
    /// # Panics
    /// If `s` is shorter.
    fn load(s: &[f32]) -> Self;

    /// Lane `k` set to `f(k)` for each lane.
    fn gather(f: impl Fn(usize) -> f32) -> Self;

    /// Lane `k`.
    fn lane(&self, k: usize) -> f32;

    /// Sets lane `k` to `v`.
    fn set_lane(&mut self, k: usize, v: f32);

    /// Per lane `if self < o { self } else { o }` (SSE's `minps`: `o` for a NaN).
    fn min(self, o: Self) -> Self;

    /// Per lane `if self > o { self } else { o }` (SSE's `maxps`: `o` for a NaN).
    fn max(self, o: Self) -> Self;

    /// `|self|` per lane (the sign bit cleared).
    fn abs(self) -> Self;

    /// Lanes where `self <= o`.
    fn le(self, o: Self) -> u32;

    /// Lanes where `self < o`.
    fn lt(self, o: Self) -> u32;

    /// Lanes where `self > o`.
    fn gt(self, o: Self) -> u32;

    /// Lanes whose sign bit is set (so `-0.0` and negative NaNs too).
    fn negative(self) -> u32;

    /// Lanes that are finite.
    fn finite(self) -> u32;

    /// Per lane: `a` in the lanes of `bits`, else `b`.
    fn select(bits: u32, a: Self, b: Self) -> Self;

    /// The smallest of the lanes in `bits` (infinity for none).
    #[inline(always)]
    fn min_of(self, bits: u32) -> f32 {
        let mut m = f32::INFINITY;
        for k in 0..Self::LANES {
            if bits & (1 << k) != 0 && self.lane(k) < m {
                m = self.lane(k);
            }
        }
        m
    }
}

impl Wide for Vec4 {
    const LANES: usize = 4;

    #[inline(always)]
    fn splat(v: f32) -> Vec4 {
        Vec4::splat(v)
    }

    #[inline(always)]
    fn load(s: &[f32]) -> Vec4 {
        Vec4::from_slice(s)
    }

    #[inline(always)]
    fn gather(f: impl Fn(usize) -> f32) -> Vec4 {
        Vec4::new(f(0), f(1), f(2), f(3))
    }

    #[inline(always)]
    fn lane(&self, k: usize) -> f32 {
        self[k]
    }

    #[inline(always)]
    fn set_lane(&mut self, k: usize, v: f32) {
        self[k] = v;
    }

    #[inline(always)]
    fn min(self, o: Vec4) -> Vec4 {
        Vec4::min(self, o)
    }

    #[inline(always)]
    fn max(self, o: Vec4) -> Vec4 {
        Vec4::max(self, o)
    }

    #[inline(always)]
    fn abs(self) -> Vec4 {
        Vec4::abs(self)
    }

    #[inline(always)]
    fn le(self, o: Vec4) -> u32 {
        self.cmple(o).bitmask()
    }

    #[inline(always)]
    fn lt(self, o: Vec4) -> u32 {
        self.cmplt(o).bitmask()
    }

    #[inline(always)]
    fn gt(self, o: Vec4) -> u32 {
        self.cmpgt(o).bitmask()
    }

    #[inline(always)]
    fn negative(self) -> u32 {
        self.is_negative_bitmask()
    }

    #[inline(always)]
    fn finite(self) -> u32 {
        self.is_finite_mask().bitmask()
    }

    #[inline(always)]
    fn select(bits: u32, a: Vec4, b: Vec4) -> Vec4 {
        let m = BVec4A::new(bits & 1 != 0, bits & 2 != 0, bits & 4 != 0, bits & 8 != 0);
        Vec4::select(m, a, b)
    }

    #[inline(always)]
    fn min_of(self, bits: u32) -> f32 {
        Wide::select(bits, self, Vec4::INFINITY).min_element()
    }
}

/// Eight lanes in two SSE registers (lanes 0–3, then 4–7): the portable form of an
/// eight-wide node's lanes. Each operation is [`Vec4`]'s on each half.
#[derive(Clone, Copy, Debug)]
pub struct Pair(pub Vec4, pub Vec4);

macro_rules! pair_ops {
    ($($trait:ident $method:ident;)*) => {$(
        impl $trait for Pair {
            type Output = Pair;
            #[inline(always)]
            fn $method(self, o: Pair) -> Pair {
                Pair(self.0.$method(o.0), self.1.$method(o.1))
            }
        }
    )*};
}

pair_ops!(Add add; Sub sub; Mul mul; Div div;);

impl Wide for Pair {
    const LANES: usize = 8;

    #[inline(always)]
    fn splat(v: f32) -> Pair {
        Pair(Vec4::splat(v), Vec4::splat(v))
    }

    #[inline(always)]
    fn load(s: &[f32]) -> Pair {
        Pair(Vec4::from_slice(&s[..4]), Vec4::from_slice(&s[4..8]))
    }

    #[inline(always)]
    fn gather(f: impl Fn(usize) -> f32) -> Pair {
        Pair(
            Vec4::new(f(0), f(1), f(2), f(3)),
            Vec4::new(f(4), f(5), f(6), f(7)),
        )
    }

    #[inline(always)]
    fn lane(&self, k: usize) -> f32 {
        if k < 4 { self.0[k] } else { self.1[k - 4] }
    }

    #[inline(always)]
    fn set_lane(&mut self, k: usize, v: f32) {
        if k < 4 {
            self.0[k] = v;
        } else {
            self.1[k - 4] = v;
        }
    }

    #[inline(always)]
    fn min(self, o: Pair) -> Pair {
        Pair(Vec4::min(self.0, o.0), Vec4::min(self.1, o.1))
    }

    #[inline(always)]
    fn max(self, o: Pair) -> Pair {
        Pair(Vec4::max(self.0, o.0), Vec4::max(self.1, o.1))
    }

    #[inline(always)]
    fn abs(self) -> Pair {
        Pair(self.0.abs(), self.1.abs())
    }

    #[inline(always)]
    fn le(self, o: Pair) -> u32 {
        Wide::le(self.0, o.0) | Wide::le(self.1, o.1) << 4
    }

    #[inline(always)]
    fn lt(self, o: Pair) -> u32 {
        Wide::lt(self.0, o.0) | Wide::lt(self.1, o.1) << 4
    }

    #[inline(always)]
    fn gt(self, o: Pair) -> u32 {
        Wide::gt(self.0, o.0) | Wide::gt(self.1, o.1) << 4
    }

    #[inline(always)]
    fn negative(self) -> u32 {
        self.0.negative() | self.1.negative() << 4
    }

    #[inline(always)]
    fn finite(self) -> u32 {
        self.0.finite() | self.1.finite() << 4
    }

    #[inline(always)]
    fn select(bits: u32, a: Pair, b: Pair) -> Pair {
        Pair(
            Wide::select(bits, a.0, b.0),
            Wide::select(bits >> 4, a.1, b.1),
        )
    }

    #[inline(always)]
    fn min_of(self, bits: u32) -> f32 {
        self.0.min_of(bits & 0xf).min(self.1.min_of(bits >> 4))
    }
}
