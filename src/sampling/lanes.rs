//! Four 32-bit integer lanes for the sampler's scrambles: SSE2 registers on x86-64 (the
//! baseline, so no runtime dispatch), plain arrays elsewhere. The compiler does not
//! vectorise these hashes on its own (SSE2 has no 32-bit multiply-low, and its cost model
//! prefers four scalar multiplies), but the bit reversals around them are four times
//! cheaper in lanes, and they dominate. Every operation is exact integer arithmetic, so
//! both forms give the same bits.

use glam::Vec4;

#[cfg(target_arch = "x86_64")]
mod imp {
    use glam::Vec4;
    use safe_arch::*;

    /// Four `u32` lanes.
    #[derive(Clone, Copy, Debug)]
    pub struct U32x4(m128i);

    impl U32x4 {
        /// Lanes `v[0]..v[3]`.
        #[inline(always)]
        pub fn new(v: [u32; 4]) -> U32x4 {
            U32x4(m128i::from(v))
        }

        /// `v` in every lane.
        #[inline(always)]
        pub fn splat(v: u32) -> U32x4 {
            U32x4(set_splat_i32_m128i(v as i32))
        }

        /// The lanes.
        #[inline(always)]
        pub fn to_array(self) -> [u32; 4] {
            self.0.into()
        }

        /// Wrapping addition per lane.
        #[inline(always)]
        pub fn wrapping_add(self, o: U32x4) -> U32x4 {
            U32x4(add_i32_m128i(self.0, o.0))
        }

        /// Bitwise xor per lane.
        #[inline(always)]
        pub fn xor(self, o: U32x4) -> U32x4 {
            U32x4(bitxor_m128i(self.0, o.0))
        }

        #[inline(always)]
        fn and(self, m: u32) -> U32x4 {
            U32x4(bitand_m128i(self.0, set_splat_i32_m128i(m as i32)))
        }

        #[inline(always)]
        fn or(self, o: U32x4) -> U32x4 {
            U32x4(bitor_m128i(self.0, o.0))
        }

        /// Shift left by `N` per lane.
        #[inline(always)]
        pub fn shl<const N: i32>(self) -> U32x4 {
            U32x4(shl_imm_u32_m128i::<N>(self.0))
        }

        /// Logical shift right by `N` per lane.
        #[inline(always)]
        pub fn shr<const N: i32>(self) -> U32x4 {
            U32x4(shr_imm_u32_m128i::<N>(self.0))
        }

        /// `self * c` modulo 2³² per lane (SSE4.1's multiply-low).
        #[inline(always)]
        #[cfg(target_feature = "sse4.1")]
        pub fn mul_lo(self, c: u32) -> U32x4 {
            U32x4(mul_32_m128i(self.0, set_splat_i32_m128i(c as i32)))
        }

        /// `self * c` modulo 2³² per lane: SSE2 has no 32-bit multiply-low, so lanes 0, 2
        /// and 1, 3 are multiplied 32x32→64 and their low halves interleaved back.
        #[inline(always)]
        #[cfg(not(target_feature = "sse4.1"))]
        pub fn mul_lo(self, c: u32) -> U32x4 {
            let c = set_splat_i32_m128i(c as i32);
            let even = mul_widen_u32_odd_m128i(self.0, c);
            let odd = mul_widen_u32_odd_m128i(shr_imm_u64_m128i::<32>(self.0), c);
            let even = shuffle_ai_f32_all_m128i::<0b00_00_10_00>(even);
            let odd = shuffle_ai_f32_all_m128i::<0b00_00_10_00>(odd);
            U32x4(unpack_low_i32_m128i(even, odd))
        }

        /// `u32::reverse_bits` per lane.
        #[inline(always)]
        #[cfg(target_feature = "ssse3")]
        pub fn reverse_bits(self) -> U32x4 {
            let rev_nibble = m128i::from([
                0x0, 0x8, 0x4, 0xc, 0x2, 0xa, 0x6, 0xe, 0x1, 0x9, 0x5, 0xd, 0x3, 0xb, 0x7, 0xfu8,
            ]);
            let lo = self.and(0x0f0f_0f0f).0;
            let hi = self.shr::<4>().and(0x0f0f_0f0f).0;
            let bytes = bitor_m128i(
                shl_imm_u16_m128i::<4>(shuffle_av_i8z_all_m128i(rev_nibble, lo)),
                shuffle_av_i8z_all_m128i(rev_nibble, hi),
            );
            let order = m128i::from([3u8, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12]);
            U32x4(shuffle_av_i8z_all_m128i(bytes, order))
        }

        /// `u32::reverse_bits` per lane.
        #[inline(always)]
        #[cfg(not(target_feature = "ssse3"))]
        pub fn reverse_bits(self) -> U32x4 {
            // Halves, bytes, nibbles, pairs and bits swapped in place.
            let x = self.shl::<16>().or(self.shr::<16>());
            let x = U32x4(bitor_m128i(
                shl_imm_u16_m128i::<8>(x.0),
                shr_imm_u16_m128i::<8>(x.0),
            ));
            let x = x
                .and(0x0f0f_0f0f)
                .shl::<4>()
                .or(x.shr::<4>().and(0x0f0f_0f0f));
            let x = x
                .and(0x3333_3333)
                .shl::<2>()
                .or(x.shr::<2>().and(0x3333_3333));
            x.and(0x5555_5555)
                .shl::<1>()
                .or(x.shr::<1>().and(0x5555_5555))
        }

        /// [`sobol1_rev`](super::super::sampler::sobol1_rev) per lane.
        #[inline(always)]
        pub fn sobol1_rev(self) -> U32x4 {
            let x = self.xor(self.shr::<1>().and(0x5555_5555));
            let x = x.xor(x.shr::<2>().and(0x3333_3333));
            let x = x.xor(x.shr::<4>().and(0x0f0f_0f0f));
            let x = x.xor(x.shr::<8>().and(0x00ff_00ff));
            x.xor(x.shr::<16>())
        }

        /// The top 24 bits of each lane as a float in `[0, 1)` (exact).
        #[inline(always)]
        pub fn to_unit(self) -> Vec4 {
            let f = convert_to_m128_from_i32_m128i(shr_imm_u32_m128i::<8>(self.0));
            Vec4::from(mul_m128(f, set_splat_m128(1.0 / (1u32 << 24) as f32)).0)
        }
    }
}

/// The plain-array form: what other targets use, and the reference the SIMD form is
/// tested against on x86-64.
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
mod portable {
    use glam::Vec4;

    /// Four `u32` lanes.
    #[derive(Clone, Copy, Debug)]
    pub struct U32x4([u32; 4]);

    impl U32x4 {
        /// Lanes `v[0]..v[3]`.
        #[inline(always)]
        pub fn new(v: [u32; 4]) -> U32x4 {
            U32x4(v)
        }

        /// `v` in every lane.
        #[inline(always)]
        pub fn splat(v: u32) -> U32x4 {
            U32x4([v; 4])
        }

        /// The lanes.
        #[inline(always)]
        pub fn to_array(self) -> [u32; 4] {
            self.0
        }

        /// Wrapping addition per lane.
        #[inline(always)]
        pub fn wrapping_add(self, o: U32x4) -> U32x4 {
            U32x4(std::array::from_fn(|k| self.0[k].wrapping_add(o.0[k])))
        }

        /// Bitwise xor per lane.
        #[inline(always)]
        pub fn xor(self, o: U32x4) -> U32x4 {
            U32x4(std::array::from_fn(|k| self.0[k] ^ o.0[k]))
        }

        /// Shift left by `N` per lane.
        #[inline(always)]
        pub fn shl<const N: i32>(self) -> U32x4 {
            U32x4(self.0.map(|v| v << N))
        }

        /// Logical shift right by `N` per lane.
        #[inline(always)]
        pub fn shr<const N: i32>(self) -> U32x4 {
            U32x4(self.0.map(|v| v >> N))
        }

        /// `self * c` modulo 2³² per lane.
        #[inline(always)]
        pub fn mul_lo(self, c: u32) -> U32x4 {
            U32x4(self.0.map(|v| v.wrapping_mul(c)))
        }

        /// `u32::reverse_bits` per lane.
        #[inline(always)]
        pub fn reverse_bits(self) -> U32x4 {
            U32x4(self.0.map(u32::reverse_bits))
        }

        /// [`sobol1_rev`](super::super::sampler::sobol1_rev) per lane.
        #[inline(always)]
        pub fn sobol1_rev(self) -> U32x4 {
            U32x4(self.0.map(super::super::sampler::sobol1_rev))
        }

        /// The top 24 bits of each lane as a float in `[0, 1)` (exact).
        #[inline(always)]
        pub fn to_unit(self) -> Vec4 {
            Vec4::from_array(
                self.0
                    .map(|v| (v >> 8) as f32 * (1.0 / (1u32 << 24) as f32)),
            )
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub use imp::U32x4;
#[cfg(not(target_arch = "x86_64"))]
pub use portable::U32x4;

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
    use super::U32x4;

    #[test]
    fn lanes_match_scalar_arithmetic() {
        // The lanes in use (SIMD on x86-64, in whichever instruction-set form the build
        // enables) and the portable form, against plain u32 arithmetic.
        use super::portable::U32x4 as Portable;
        let mut s = 0x1234_5678u32;
        for i in 0..100_000u32 {
            let v: [u32; 4] = std::array::from_fn(|k| {
                s = crate::sampling::sampler::hash(s);
                // Include edge patterns: 0, all ones, single bits.
                match (i % 16, k) {
                    (0, 0) => 0,
                    (0, 1) => u32::MAX,
                    (1, _) => 1 << ((i / 16 + k as u32) % 32),
                    _ => s,
                }
            });
            let (x, p) = (U32x4::new(v), Portable::new(v));
            assert_eq!(x.to_array(), v);
            assert_eq!(p.to_array(), v);
            let rev = v.map(u32::reverse_bits);
            assert_eq!(x.reverse_bits().to_array(), rev);
            assert_eq!(p.reverse_bits().to_array(), rev);
            let mul = v.map(|a| a.wrapping_mul(s | 1));
            assert_eq!(x.mul_lo(s | 1).to_array(), mul);
            assert_eq!(p.mul_lo(s | 1).to_array(), mul);
            let add = v.map(|a| a.wrapping_add(s));
            assert_eq!(x.wrapping_add(U32x4::splat(s)).to_array(), add);
            assert_eq!(p.wrapping_add(Portable::splat(s)).to_array(), add);
            let xor = v.map(|a| a ^ s);
            assert_eq!(x.xor(U32x4::splat(s)).to_array(), xor);
            assert_eq!(p.xor(Portable::splat(s)).to_array(), xor);
            assert_eq!(x.shl::<6>().to_array(), v.map(|a| a << 6));
            assert_eq!(p.shl::<6>().to_array(), v.map(|a| a << 6));
            assert_eq!(x.shr::<15>().to_array(), v.map(|a| a >> 15));
            assert_eq!(p.shr::<15>().to_array(), v.map(|a| a >> 15));
            let sobol = v.map(crate::sampling::sampler::sobol1_rev);
            assert_eq!(x.sobol1_rev().to_array(), sobol);
            assert_eq!(p.sobol1_rev().to_array(), sobol);
            let unit = v.map(|a| (a >> 8) as f32 / (1u32 << 24) as f32);
            assert_eq!(x.to_unit().to_array(), unit);
            assert_eq!(p.to_unit().to_array(), unit);
        }
    }
}
