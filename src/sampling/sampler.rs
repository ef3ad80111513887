//! An Owen-scrambled Sobol sampler (Burley, "Practical Hash-based Owen Scrambling",
//! JCGT 2020) keyed by (seed, frame, pixel, sample index).
//!
//! Each call to [`Sampler::next_2d`] takes a fresh pair of dimensions: the first two Sobol
//! dimensions, with the sample index shuffled and the values nested-uniform scrambled
//! under a hash of (pixel seed, pair index). Within a pixel the `spp` points of every pair
//! are stratified (a (0,2)-sequence: any power-of-two prefix is perfectly stratified);
//! different pairs and different pixels are decorrelated. Nothing depends on threads or
//! tile order: a sample is a pure function of its key.
//!
//! The hashes and scrambles are written once, over [`U32Lanes`]: the sampler uses them
//! at width 1 (`u32`), the camera's four pixels and a light's four shadow samples at
//! [`U32x4`] (or, where the CPU has AVX2, at four lanes in SSE4.1's and SSSE3's
//! instructions, see `cpu::with_u32x4`), with the same bits per lane.

use super::lanes::{Lanes4, Points4, U32x4};
use crate::math::Vec2;
use crate::simd::{F32Lanes, U32Lanes};
use glam::Vec4;

/// Per-camera-sample random number source; consumes dimensions in call order.
#[derive(Clone, Copy, Debug)]
pub struct Sampler {
    seed: u32,
    index: u32,
    dimension: u32,
}

/// A 32-bit integer hash with good avalanche (Wellons' "lowbias32"), per lane.
#[inline(always)]
pub fn hash<L: U32Lanes>(x: L) -> L {
    let x = (x ^ x.shr::<16>()).mul_lo(0x7feb_352d);
    let x = (x ^ x.shr::<15>()).mul_lo(0x846c_a68b);
    x ^ x.shr::<16>()
}

/// Combines a seed with a value, per lane.
#[inline(always)]
pub fn hash_combine<L: U32Lanes>(seed: L, v: L) -> L {
    let mixed = v
        .wrapping_add(L::splat(0x9e37_79b9))
        .wrapping_add(seed.shl::<6>())
        .wrapping_add(seed.shr::<2>());
    hash(seed ^ mixed)
}

#[cfg(test)]
fn sobol0(i: u32) -> u32 {
    i.reverse_bits()
}

/// The second Sobol dimension of a single index bit pattern, bit by bit (reference).
#[cfg(test)]
const fn sobol1_slow(mut i: u32) -> u32 {
    let mut v: u32 = 1 << 31;
    let mut r = 0;
    while i != 0 {
        if i & 1 != 0 {
            r ^= v;
        }
        i >>= 1;
        v ^= v >> 1;
    }
    r
}

/// The second Sobol dimension of index `i`, bit-reversed (the form the scramble takes it
/// in). Its generator matrix is Pascal's triangle mod 2: by Lucas's theorem, bit `m` of the
/// reversed value is the parity of the index bits `j ⊇ m` (as 5-bit positions), a superset
/// transform done in five shift-mask-xor steps, per lane.
#[inline(always)]
pub(crate) fn sobol1_rev<L: U32Lanes>(i: L) -> L {
    let x = i ^ (i.shr::<1>() & L::splat(0x5555_5555));
    let x = x ^ (x.shr::<2>() & L::splat(0x3333_3333));
    let x = x ^ (x.shr::<4>() & L::splat(0x0f0f_0f0f));
    let x = x ^ (x.shr::<8>() & L::splat(0x00ff_00ff));
    x ^ x.shr::<16>()
}

#[cfg(test)]
fn sobol1(i: u32) -> u32 {
    sobol1_rev(i).reverse_bits()
}

/// [`nested_uniform_scramble`] of the value whose bit reversal is `x_rev` (Sobol
/// coordinates come bit-reversed for free: the first dimension of `i` is `i` reversed).
#[inline(always)]
fn scramble_reversed<L: U32Lanes>(x_rev: L, seed: L) -> L {
    laine_karras(x_rev, seed).reverse_bits()
}

/// Point `i` (an already shuffled index) of the 2D Sobol sequence, scrambled, per lane.
#[inline(always)]
fn sobol_point<L: U32Lanes>(i: L, seed_x: L, seed_y: L) -> (L::Float, L::Float) {
    let x = scramble_reversed(i, seed_x);
    let y = scramble_reversed(sobol1_rev(i), seed_y);
    (to_unit(x), to_unit(y))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::{U32x4, hash, hash_combine, laine_karras, nested_uniform_scramble, sobol1_rev};
    use crate::simd::U32Lanes;

    /// `n` sets of four lanes and a scalar operand: random bits, with edge patterns mixed
    /// in (zero, all ones, single bits, the top of the range).
    pub(crate) fn lane_patterns(n: u32) -> impl Iterator<Item = ([u32; 4], u32)> {
        let mut s = 0x1234_5678u32;
        (0..n).map(move |i| {
            let v: [u32; 4] = std::array::from_fn(|k| {
                s = hash(s);
                match (i % 16, k) {
                    (0, 0) => 0,
                    (0, 1) => u32::MAX,
                    (0, 2) => 1 << 31,
                    (0, 3) => (1 << 24) - 1,
                    (1, _) => 1 << ((i / 16 + k as u32) % 32),
                    (2, _) => !(1 << ((i / 16 + k as u32) % 32)),
                    _ => s,
                }
            });
            s = hash(s);
            let scalar = match i % 7 {
                0 => 0,
                1 => u32::MAX,
                _ => s,
            };
            (v, scalar)
        })
    }

    /// Kernel `$f` (a generic fn of two lane values) at [`U32x4`], in the form in use (SIMD
    /// on x86-64) and the portable one, equals `$f` at `u32` lane by lane: one kernel,
    /// tested against itself at width 1.
    macro_rules! assert_lanes_eq {
        ($f:expr) => {{
            use crate::sampling::lanes::portable::U32x4 as Portable;
            for (v, s) in lane_patterns(20_000) {
                let want = v.map(|a| $f(a, s));
                let got = $f(U32x4::new(v), U32x4::splat(s)).to_array();
                assert_eq!(got, want, "{v:x?} {s:x}");
                let got = $f(Portable::new(v), Portable::splat(s)).to_array();
                assert_eq!(got, want, "portable: {v:x?} {s:x}");
                // Lanes against lanes too (different operands per lane).
                let w = v.map(hash);
                let want: [u32; 4] = std::array::from_fn(|k| $f(v[k], w[k]));
                assert_eq!($f(U32x4::new(v), U32x4::new(w)).to_array(), want);
                assert_eq!($f(Portable::new(v), Portable::new(w)).to_array(), want);
            }
        }};
    }

    #[test]
    fn hash_lanes_equal_width_1() {
        fn h<L: U32Lanes>(x: L, _: L) -> L {
            hash(x)
        }
        assert_lanes_eq!(h);
        assert_lanes_eq!(hash_combine);
    }

    #[test]
    fn scramble_lanes_equal_width_1() {
        assert_lanes_eq!(laine_karras);
        assert_lanes_eq!(nested_uniform_scramble);
    }

    #[test]
    fn sobol_lanes_equal_width_1() {
        fn sobol<L: U32Lanes>(x: L, _: L) -> L {
            sobol1_rev(x)
        }
        assert_lanes_eq!(sobol);
        use crate::sampling::lanes::portable::U32x4 as Portable;
        for (v, _) in lane_patterns(20_000) {
            let want = v.map(|a| super::to_unit(a).to_bits());
            let got = super::to_unit(U32x4::new(v)).to_array().map(f32::to_bits);
            assert_eq!(got, want, "{v:x?}");
            let got = super::to_unit(Portable::new(v))
                .to_array()
                .map(f32::to_bits);
            assert_eq!(got, want, "portable: {v:x?}");
        }
    }

    #[test]
    fn superset_transform_matches_the_bitwise_definition() {
        let mut x = 1u32;
        for _ in 0..100_000 {
            x = super::hash(x);
            assert_eq!(super::sobol1(x), super::sobol1_slow(x));
        }
    }

    /// Four points at a time (in SIMD lanes) are the points one at a time, bit for bit.
    #[test]
    fn points4_equal_point() {
        use super::{Dimension, Dimension4};
        for seed in 0..50u32 {
            let dims: [Dimension; 4] =
                std::array::from_fn(|k| Dimension::new(super::hash(seed * 4 + k as u32), 1));
            let lanes = |f: fn(&Dimension) -> u32| U32x4::new(dims.map(|d| f(&d)));
            let four = Dimension4 {
                pair_seed: lanes(|d| d.pair_seed),
                seed_x: lanes(|d| d.seed_x),
                seed_y: lanes(|d| d.seed_y),
            };
            let keys =
                super::Sampler::pixel_keys4(u64::from(seed) << 29 | 5, seed, [0, 1, 7, 99], 3);
            let from_keys = Dimension4::of_pixels(keys, 1);
            for k in 0..4 {
                let key =
                    super::Sampler::pixel_key(u64::from(seed) << 29 | 5, seed, [0, 1, 7, 99][k], 3);
                assert_eq!(keys.to_array()[k], key);
                let want = Dimension::new(key, 1).point(seed * 7);
                assert_eq!(
                    from_keys.points(seed * 7).get(k).to_array(),
                    want.to_array()
                );
            }
            for index in [0u32, 1, 7, 100, 65_535, u32::MAX] {
                let p = four.points(index);
                for (k, d) in dims.iter().enumerate() {
                    assert_eq!(p.get(k).to_array(), d.point(index).to_array());
                }
            }
        }
        for count in [4u32, 12, 64, 9, 7] {
            for index in [0u32, 3, 1000] {
                let set = Dimension::new(super::hash(count), 5).set(index, count);
                for j in (0..count.saturating_sub(3)).step_by(4) {
                    let four = set.points4(j);
                    for k in 0..4 {
                        assert_eq!(four.get(k).to_array(), set.point(j + k as u32).to_array());
                    }
                }
            }
        }
    }

    /// A power-of-two set is the same points as shuffling each index on its own, only in
    /// another order.
    #[test]
    fn block_sets_hold_the_shuffled_points() {
        use super::{Dimension, nested_uniform_scramble, sobol0, sobol1, to_unit};
        for (seed, count) in [(1u32, 64u32), (7, 16), (99, 2), (1234, 256)] {
            let d = Dimension::new(super::hash(seed), 3);
            for index in [0u32, 1, 5, 31] {
                let set = d.set(index, count);
                assert!(set.block);
                let mut got: Vec<_> = (0..count).map(|j| set.point(j).to_array()).collect();
                let mut want: Vec<_> = (0..count)
                    .map(|j| {
                        let i = nested_uniform_scramble(index * count + j, d.pair_seed);
                        let x = nested_uniform_scramble(sobol0(i), d.seed_x);
                        let y = nested_uniform_scramble(sobol1(i), d.seed_y);
                        [to_unit(x), to_unit(y)]
                    })
                    .collect();
                got.sort_by(|a, b| a.partial_cmp(b).unwrap());
                want.sort_by(|a, b| a.partial_cmp(b).unwrap());
                assert_eq!(got, want, "seed {seed} count {count} index {index}");
            }
        }
    }
}

/// The Laine–Karras hash of `x` under `seed`, per lane: an Owen scramble of the
/// bit-reversed value (Burley 2020, with his improved multipliers).
#[inline(always)]
fn laine_karras<L: U32Lanes>(x: L, seed: L) -> L {
    let mut x = x.wrapping_add(seed);
    for c in LK_MULTIPLIERS {
        x = x ^ x.mul_lo(c);
    }
    x
}

/// The Laine–Karras hash's multipliers (all even, so bit k of the result depends only on
/// bits up to k: the nested uniform scramble's structure).
const LK_MULTIPLIERS: [u32; 4] = [0x6c50_b47c, 0xb82f_1e52, 0xc7af_e638, 0x8d22_f6e6];

/// Owen scrambling of `x` under `seed` (all bits, nested uniformly), per lane.
#[inline(always)]
fn nested_uniform_scramble<L: U32Lanes>(x: L, seed: L) -> L {
    laine_karras(x.reverse_bits(), seed).reverse_bits()
}

/// The top 24 bits as a float in `[0, 1)`, per lane (exactly representable, strictly
/// below 1).
#[inline(always)]
fn to_unit<L: U32Lanes>(x: L) -> L::Float {
    x.shr::<8>().to_f32_exact() * L::Float::splat(1.0 / (1u32 << 24) as f32)
}

impl Sampler {
    /// The sampler for sample `sample` of pixel `(x, y)` in `frame`, under scene `seed`.
    #[inline]
    pub fn new(seed: u64, frame: u32, x: u32, y: u32, sample: u32) -> Sampler {
        Sampler::for_pixel(Sampler::pixel_key(seed, frame, x, y), sample)
    }

    /// The part of the key shared by all samples of a pixel (computed once per pixel).
    #[inline]
    pub fn pixel_key(seed: u64, frame: u32, x: u32, y: u32) -> u32 {
        pixel_keys(seed, frame, x, y)
    }

    /// [`Sampler::pixel_key`] of four pixels of row `y`, in lanes.
    #[inline]
    pub fn pixel_keys4(seed: u64, frame: u32, x: [u32; 4], y: u32) -> U32x4 {
        pixel_keys(seed, frame, U32x4::new(x), y)
    }

    /// The sampler for sample `sample` of the pixel with key `pixel` (see
    /// [`Sampler::pixel_key`]); the same as [`Sampler::new`].
    #[inline]
    pub fn for_pixel(pixel: u32, sample: u32) -> Sampler {
        Sampler {
            seed: pixel,
            index: sample,
            dimension: 0,
        }
    }

    /// The next two dimensions, each in `[0, 1)`.
    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        self.next_2d_set(1).point(0)
    }

    /// The next pair of dimensions for a set of `count` points drawn together (the shadow
    /// rays to one light): point `j` of sample `i` is point `i * count + j` of one
    /// sequence, so the whole pixel's `spp * count` points are stratified together.
    #[inline]
    pub fn next_2d_set(&mut self, count: u32) -> SampleSet {
        let set = Dimension::new(self.seed, self.dimension).set(self.index, count);
        self.dimension += 1;
        set
    }

    /// Continues at dimension `dimension` (after the caller drew the dimensions before it
    /// through [`Dimension`]s shared by the pixel's samples).
    #[inline]
    pub fn at_dimension(mut self, dimension: u32) -> Sampler {
        self.dimension = dimension;
        self
    }

    /// The next dimension in `[0, 1)` (uses one pair; the second value is dropped).
    #[inline]
    pub fn next_1d(&mut self) -> f32 {
        self.next_2d().x
    }
}

/// [`Sampler::pixel_key`] of the pixels in columns `x` (lanes) of row `y`.
#[inline(always)]
fn pixel_keys<L: U32Lanes>(seed: u64, frame: u32, x: L, y: u32) -> L {
    let s = hash_combine(hash(seed as u32), (seed >> 32) as u32);
    let s = L::splat(hash_combine(s, frame));
    hash_combine(hash_combine(s, x), L::splat(y))
}

/// The scrambling seeds of one pair of dimensions of a pixel (or, lanes as pixels, of
/// several): the same for all of the pixel's samples, so the renderer computes those of
/// the camera dimensions once per pixel.
#[derive(Clone, Copy, Debug)]
pub struct Dimension<L = u32> {
    pair_seed: L,
    seed_x: L,
    seed_y: L,
}

/// The same pair of dimensions of four pixels (the camera's film or lens dimension of
/// four neighbouring pixels), lanes as pixels: their points are scrambled side by side.
pub type Dimension4 = Dimension<U32x4>;

impl<L: U32Lanes> Dimension<L> {
    /// Pair `dimension` of the pixels with keys `pixel` (see [`Sampler::pixel_key`]).
    #[inline(always)]
    fn of_lanes(pixel: L, dimension: u32) -> Dimension<L> {
        let pair_seed = hash_combine(pixel, L::splat(dimension));
        Dimension {
            pair_seed,
            seed_x: hash_combine(pair_seed, L::splat(0x5851_f42d)),
            seed_y: hash_combine(pair_seed, L::splat(0x1405_7b7e)),
        }
    }

    /// The point of sample `index` in each lane's pair, as `(x, y)` lanes.
    #[inline(always)]
    fn point_lanes(&self, index: u32) -> (L::Float, L::Float) {
        // The index shuffle, with the bit reversal of the (shared) index done once.
        let i = laine_karras(L::splat(index.reverse_bits()), self.pair_seed).reverse_bits();
        sobol_point(i, self.seed_x, self.seed_y)
    }
}

impl Dimension {
    /// Pair `dimension` of the pixel with key `pixel` (see [`Sampler::pixel_key`]).
    #[inline]
    pub fn new(pixel: u32, dimension: u32) -> Dimension {
        Dimension::of_lanes(pixel, dimension)
    }

    /// The set of `count` points of sample `index` in this pair.
    #[inline]
    pub fn set(self, index: u32, count: u32) -> SampleSet {
        let first = index.wrapping_mul(count);
        // The shuffle is a nested uniform scramble of the index: it maps an aligned block
        // of 2^k indices onto an aligned block of 2^k (bits above k of the result depend
        // only on bits above k of the index), so a power-of-two set is exactly the points
        // of one block, and the block's points need no shuffle each (in another order,
        // which a sum over the set does not see).
        let block = count > 1 && count.is_power_of_two();
        SampleSet {
            pair_seed: self.pair_seed,
            seed_x: self.seed_x,
            seed_y: self.seed_y,
            first: if block {
                nested_uniform_scramble(first, self.pair_seed) & !(count - 1)
            } else {
                first
            },
            block,
        }
    }

    /// The point of sample `index` in this pair (what [`Sampler::next_2d`] returns:
    /// `self.set(index, 1).point(0)`).
    #[inline]
    pub fn point(self, index: u32) -> Vec2 {
        self.point_lanes(index).into()
    }
}

impl Dimension4 {
    /// Pair `dimension` of the four pixels with keys `pixels` (see
    /// [`Sampler::pixel_keys4`]): the same as [`Dimension::new`] per lane.
    #[inline]
    pub fn of_pixels(pixels: U32x4, dimension: u32) -> Dimension4 {
        Dimension::of_lanes(pixels, dimension)
    }

    /// The same seeds in another form of four lanes (one that runs the same kernels in
    /// other instructions, see `cpu::with_u32x4`).
    #[inline(always)]
    pub(crate) fn to_lanes<L: Lanes4>(self) -> Dimension<L> {
        Dimension {
            pair_seed: L::from(self.pair_seed),
            seed_x: L::from(self.seed_x),
            seed_y: L::from(self.seed_y),
        }
    }
}

impl<L: U32Lanes<Float = Vec4>> Dimension<L> {
    /// The point of sample `index` in each of four pixels' pairs: the same values as
    /// [`Dimension::point`].
    #[inline(always)]
    pub fn points(&self, index: u32) -> Points4 {
        let (x, y) = self.point_lanes(index);
        Points4 { x, y }
    }
}

/// A pair of dimensions shared by a set of points (see [`Sampler::next_2d_set`]).
#[derive(Clone, Copy, Debug)]
pub struct SampleSet {
    /// Shuffles the sample index.
    pair_seed: u32,
    /// Scramble the two coordinates.
    seed_x: u32,
    seed_y: u32,
    /// First index of the set (for a block: the first shuffled index).
    first: u32,
    /// Whether the set is one aligned block of shuffled indices.
    block: bool,
}

impl SampleSet {
    /// Points `j + offsets` (lanes) of the set, as `(x, y)` lanes.
    #[inline(always)]
    fn point_lanes<L: U32Lanes>(&self, j: u32, offsets: L) -> (L::Float, L::Float) {
        // Point `first + j` of the shuffled, Owen-scrambled 2D Sobol sequence.
        let i = L::splat(self.first.wrapping_add(j)).wrapping_add(offsets);
        let i = if self.block {
            i
        } else {
            nested_uniform_scramble(i, L::splat(self.pair_seed))
        };
        sobol_point(i, L::splat(self.seed_x), L::splat(self.seed_y))
    }

    /// Point `j` of the set, in `[0, 1)²`.
    #[inline]
    pub fn point(&self, j: u32) -> Vec2 {
        self.point_lanes(j, 0).into()
    }

    /// Points `j..j + 4` of the set, the same values as [`SampleSet::point`], computed
    /// together in SIMD lanes.
    #[inline]
    pub fn points4(&self, j: u32) -> Points4 {
        self.points4_in::<U32x4>(j)
    }

    /// [`SampleSet::points4`] computed in lanes `L` (see `cpu::with_u32x4`).
    #[inline(always)]
    pub(crate) fn points4_in<L: Lanes4>(&self, j: u32) -> Points4 {
        let (x, y) = self.point_lanes(j, L::from(U32x4::new([0, 1, 2, 3])));
        Points4 { x, y }
    }
}
