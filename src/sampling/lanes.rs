//! Four 32-bit integer lanes for the sampler's scrambles: SSE2 registers on x86-64 (the
//! baseline; where the CPU has AVX2 the renderer's camera and area-light loops use
//! `cpu.rs`'s SSE4.1 and SSSE3 form instead, see `cpu::with_u32x4`), plain
//! arrays elsewhere. The compiler does not
//! vectorise these hashes on its own (SSE2 has no 32-bit multiply-low, and its cost model
//! prefers four scalar multiplies), but the bit reversals around them are four times
//! cheaper in lanes, and they dominate. Every operation is exact integer arithmetic, so
//! both forms give the same bits.
//!
//! [`U32x4`] supplies only the primitive operations of
//! [`U32Lanes`](crate::simd::U32Lanes); the kernels built
//! from them (hashes, scrambles, the Sobol dimension) are written once, over the trait,
//! in [`sampler`](super::sampler).

use glam::Vec4;

/// The bitwise operators of a lane type `$ty` (a wrapper of one register or array),
/// each through `$op` on the wrapped values.
macro_rules! bit_ops {
    ($ty:ident, $($trait:ident $method:ident $op:expr;)*) => {$(
        impl std::ops::$trait for $ty {
            type Output = $ty;
            #[inline(always)]
            fn $method(self, o: $ty) -> $ty {
                $ty($op(self.0, o.0))
            }
        }
    )*};
}

#[cfg(target_arch = "x86_64")]
mod imp {
    use crate::simd::U32Lanes;
    use glam::Vec4;
    use safe_arch::*;

    /// Four `u32` lanes.
    #[derive(Clone, Copy, Debug)]
    pub struct U32x4(m128i);

    bit_ops!(U32x4,
        BitXor bitxor bitxor_m128i;
        BitAnd bitand bitand_m128i;
        BitOr bitor bitor_m128i;
    );

    impl U32x4 {
        /// Lanes `v[0]..v[3]`.
        #[inline(always)]
        pub fn new(v: [u32; 4]) -> U32x4 {
            U32x4(m128i::from(v))
        }

        /// The lanes.
        #[inline(always)]
        pub fn to_array(self) -> [u32; 4] {
            self.0.into()
        }
    }

    impl U32Lanes for U32x4 {
        type Float = Vec4;

        #[inline(always)]
        fn splat(v: u32) -> U32x4 {
            U32x4(set_splat_i32_m128i(v as i32))
        }

        #[inline(always)]
        fn wrapping_add(self, o: U32x4) -> U32x4 {
            U32x4(add_i32_m128i(self.0, o.0))
        }

        /// SSE4.1's multiply-low.
        #[inline(always)]
        #[cfg(target_feature = "sse4.1")]
        fn mul_lo(self, c: u32) -> U32x4 {
            U32x4(mul_32_m128i(self.0, set_splat_i32_m128i(c as i32)))
        }

        /// SSE2 has no 32-bit multiply-low, so lanes 0, 2 and 1, 3 are multiplied
        /// 32x32→64 and their low halves interleaved back.
        #[inline(always)]
        #[cfg(not(target_feature = "sse4.1"))]
        fn mul_lo(self, c: u32) -> U32x4 {
            let c = set_splat_i32_m128i(c as i32);
            let even = mul_widen_u32_odd_m128i(self.0, c);
            let odd = mul_widen_u32_odd_m128i(shr_imm_u64_m128i::<32>(self.0), c);
            let even = shuffle_ai_f32_all_m128i::<0b00_00_10_00>(even);
            let odd = shuffle_ai_f32_all_m128i::<0b00_00_10_00>(odd);
            U32x4(unpack_low_i32_m128i(even, odd))
        }

        #[inline(always)]
        fn shl<const N: i32>(self) -> U32x4 {
            U32x4(shl_imm_u32_m128i::<N>(self.0))
        }

        #[inline(always)]
        fn shr<const N: i32>(self) -> U32x4 {
            U32x4(shr_imm_u32_m128i::<N>(self.0))
        }

        /// Nibbles reversed by an SSSE3 byte-shuffle lookup, then bytes reordered.
        #[inline(always)]
        #[cfg(target_feature = "ssse3")]
        fn reverse_bits(self) -> U32x4 {
            let rev_nibble = m128i::from([
                0x0, 0x8, 0x4, 0xc, 0x2, 0xa, 0x6, 0xe, 0x1, 0x9, 0x5, 0xd, 0x3, 0xb, 0x7, 0xfu8,
            ]);
            let nibbles = U32x4::splat(0x0f0f_0f0f);
            let lo = (self & nibbles).0;
            let hi = (self.shr::<4>() & nibbles).0;
            let bytes = bitor_m128i(
                shl_imm_u16_m128i::<4>(shuffle_av_i8z_all_m128i(rev_nibble, lo)),
                shuffle_av_i8z_all_m128i(rev_nibble, hi),
            );
            let order = m128i::from([3u8, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12]);
            U32x4(shuffle_av_i8z_all_m128i(bytes, order))
        }

        /// Halves, bytes, nibbles, pairs and bits swapped in place.
        #[inline(always)]
        #[cfg(not(target_feature = "ssse3"))]
        fn reverse_bits(self) -> U32x4 {
            let x = self.shl::<16>() | self.shr::<16>();
            let x = U32x4(bitor_m128i(
                shl_imm_u16_m128i::<8>(x.0),
                shr_imm_u16_m128i::<8>(x.0),
            ));
            let m = U32x4::splat(0x0f0f_0f0f);
            let x = (x & m).shl::<4>() | (x.shr::<4>() & m);
            let m = U32x4::splat(0x3333_3333);
            let x = (x & m).shl::<2>() | (x.shr::<2>() & m);
            let m = U32x4::splat(0x5555_5555);
            (x & m).shl::<1>() | (x.shr::<1>() & m)
        }

        /// Signed conversion (SSE2 has no unsigned one): exact below 2²⁴.
        #[inline(always)]
        fn to_f32_exact(self) -> Vec4 {
            Vec4::from(convert_to_m128_from_i32_m128i(self.0).0)
        }
    }
}

/// The plain-array form: what other targets use, and the reference the SIMD form is
/// tested against on x86-64.
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
pub(super) mod portable {
    use crate::simd::U32Lanes;
    use glam::Vec4;

    /// Four `u32` lanes.
    #[derive(Clone, Copy, Debug)]
    pub struct U32x4([u32; 4]);

    bit_ops!(U32x4,
        BitXor bitxor |a: [u32; 4], b: [u32; 4]| std::array::from_fn(|k| a[k] ^ b[k]);
        BitAnd bitand |a: [u32; 4], b: [u32; 4]| std::array::from_fn(|k| a[k] & b[k]);
        BitOr bitor |a: [u32; 4], b: [u32; 4]| std::array::from_fn(|k| a[k] | b[k]);
    );

    impl U32x4 {
        /// Lanes `v[0]..v[3]`.
        #[inline(always)]
        pub fn new(v: [u32; 4]) -> U32x4 {
            U32x4(v)
        }

        /// The lanes.
        #[inline(always)]
        pub fn to_array(self) -> [u32; 4] {
            self.0
        }
    }

    impl U32Lanes for U32x4 {
        type Float = Vec4;

        #[inline(always)]
        fn splat(v: u32) -> U32x4 {
            U32x4([v; 4])
        }

        #[inline(always)]
        fn wrapping_add(self, o: U32x4) -> U32x4 {
            U32x4(std::array::from_fn(|k| self.0[k].wrapping_add(o.0[k])))
        }

        #[inline(always)]
        fn mul_lo(self, c: u32) -> U32x4 {
            U32x4(self.0.map(|v| v.wrapping_mul(c)))
        }

        #[inline(always)]
        fn shl<const N: i32>(self) -> U32x4 {
            U32x4(self.0.map(|v| v << N))
        }

        #[inline(always)]
        fn shr<const N: i32>(self) -> U32x4 {
            U32x4(self.0.map(|v| v >> N))
        }

        #[inline(always)]
        fn reverse_bits(self) -> U32x4 {
            U32x4(self.0.map(u32::reverse_bits))
        }

        #[inline(always)]
        fn to_f32_exact(self) -> Vec4 {
            Vec4::from_array(self.0.map(|v| v as f32))
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub use imp::U32x4;
#[cfg(not(target_arch = "x86_64"))]
pub use portable::U32x4;

/// Four `u32` lanes in any form that runs the sampler's kernels and takes its lanes
/// from [`U32x4`]: [`U32x4`] itself, or `cpu.rs`'s SSE4.1 and SSSE3 form (see
/// `cpu::with_u32x4`).
pub trait Lanes4: crate::simd::U32Lanes<Float = Vec4> + From<U32x4> {}

impl<L: crate::simd::U32Lanes<Float = Vec4> + From<U32x4>> Lanes4 for L {}

/// Four points in `[0, 1)²`, lanes as points: `x[k], y[k]` is point `k`.
#[derive(Clone, Copy, Debug)]
pub struct Points4 {
    /// First coordinates.
    pub x: Vec4,
    /// Second coordinates.
    pub y: Vec4,
}

impl Points4 {
    /// Point `k`.
    #[inline(always)]
    pub fn get(&self, k: usize) -> glam::Vec2 {
        glam::Vec2::new(self.x[k], self.y[k])
    }

    /// Four points given one by one.
    #[inline(always)]
    pub fn from_points(p: [glam::Vec2; 4]) -> Points4 {
        Points4 {
            x: Vec4::from_array(p.map(|p| p.x)),
            y: Vec4::from_array(p.map(|p| p.y)),
        }
    }

    /// All four points at zero.
    pub const ZERO: Points4 = Points4 {
        x: Vec4::ZERO,
        y: Vec4::ZERO,
    };
}

#[cfg(test)]
mod tests {
    use crate::simd::U32Lanes;

    /// Every primitive of `L` on lanes `v` (and scalar operand `s`) against the same
    /// primitive at width 1, lane by lane.
    fn primitives_match<L: U32Lanes<Float = glam::Vec4>>(
        v: [u32; 4],
        s: u32,
        new: fn([u32; 4]) -> L,
        lanes: fn(L) -> [u32; 4],
    ) {
        let x = new(v);
        let each = |f: &dyn Fn(u32) -> u32| v.map(f);
        assert_eq!(lanes(x), v);
        assert_eq!(lanes(L::splat(s)), [s; 4]);
        assert_eq!(lanes(x.reverse_bits()), each(&|a| a.reverse_bits()));
        assert_eq!(lanes(x.mul_lo(s | 1)), each(&|a| a.mul_lo(s | 1)));
        assert_eq!(
            lanes(x.wrapping_add(L::splat(s))),
            each(&|a| a.wrapping_add(s))
        );
        assert_eq!(lanes(x ^ L::splat(s)), each(&|a| a ^ s));
        assert_eq!(lanes(x & L::splat(s)), each(&|a| a & s));
        assert_eq!(lanes(x | L::splat(s)), each(&|a| a | s));
        assert_eq!(lanes(x.shl::<6>()), each(&|a| a.shl::<6>()));
        assert_eq!(lanes(x.shr::<15>()), each(&|a| a.shr::<15>()));
        let small = x.shr::<8>();
        let want = each(&|a| a.shr::<8>().to_f32_exact().to_bits());
        assert_eq!(small.to_f32_exact().to_array().map(f32::to_bits), want);
    }

    #[test]
    fn primitives_match_scalar_arithmetic() {
        // The lanes in use (SIMD on x86-64, in whichever instruction-set form the build
        // enables) and the portable form, against plain u32 arithmetic.
        use super::U32x4;
        use super::portable::U32x4 as Portable;
        for (v, s) in crate::sampling::sampler::tests::lane_patterns(100_000) {
            primitives_match(v, s, U32x4::new, U32x4::to_array);
            primitives_match(v, s, Portable::new, Portable::to_array);
        }
    }
}
