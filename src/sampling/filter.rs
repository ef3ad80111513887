//! Pixel reconstruction filters, applied by filter importance sampling (pbrt-v4's
//! `FilterSampler`): each pixel's camera samples are placed about its centre with the
//! density of the filter's magnitude, and each carries the weight `f / pdf` (its sign for
//! filters with negative lobes, and the small ripple of the tabulation), so a pixel is
//! the weighted mean `Σ w L / Σ w` of its own samples. This equals the filter's convolution
//! of the image in expectation, as splatting would, but keeps every pixel a function of
//! its own samples only: no sample crosses a tile, the image is the same whatever the
//! tiling and thread count, and pixel noise stays uncorrelated (which denoisers want).
//!
//! The filters are separable, `f(x, y) = f(x) f(y)`, as pbrt's are; `x` and `y` are
//! offsets from the pixel centre in pixels.

/// A pixel filter and its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PixelFilter {
    /// Each pixel averages the samples over its own square (radius 0.5).
    Box,
    /// `max(0, 1 - |x| / radius)`.
    Triangle {
        /// Half-width in pixels.
        radius: f32,
    },
    /// `max(0, exp(-alpha x²) - exp(-alpha radius²))`.
    Gaussian {
        /// Half-width in pixels.
        radius: f32,
        /// Falloff (2 is a standard deviation of half a pixel).
        alpha: f32,
    },
    /// Mitchell and Netravali's cubic with parameters `b` and `c`, stretched over
    /// `radius` (negative lobes sharpen).
    Mitchell {
        /// Half-width in pixels.
        radius: f32,
        /// The B parameter.
        b: f32,
        /// The C parameter.
        c: f32,
    },
    /// The four-term Blackman–Harris window over `[-radius, radius]`.
    BlackmanHarris {
        /// Half-width in pixels.
        radius: f32,
    },
}

impl PixelFilter {
    /// Half-width in pixels: the filter is zero beyond it.
    pub fn radius(&self) -> f32 {
        match *self {
            PixelFilter::Box => 0.5,
            PixelFilter::Triangle { radius }
            | PixelFilter::Gaussian { radius, .. }
            | PixelFilter::Mitchell { radius, .. }
            | PixelFilter::BlackmanHarris { radius } => radius,
        }
    }

    /// The one-dimensional filter at offset `x` (pixels).
    pub fn eval(&self, x: f32) -> f32 {
        let r = self.radius();
        let a = x.abs();
        if a > r {
            return 0.0;
        }
        match *self {
            PixelFilter::Box => 1.0,
            PixelFilter::Triangle { radius } => (1.0 - a / radius).max(0.0),
            PixelFilter::Gaussian { radius, alpha } => {
                ((-alpha * x * x).exp() - (-alpha * radius * radius).exp()).max(0.0)
            }
            PixelFilter::Mitchell { radius, b, c } => {
                // The cubic is defined on |t| <= 2.
                let t = 2.0 * a / radius;
                if t < 1.0 {
                    ((12.0 - 9.0 * b - 6.0 * c) * t * t * t
                        + (-18.0 + 12.0 * b + 6.0 * c) * t * t
                        + (6.0 - 2.0 * b))
                        / 6.0
                } else {
                    ((-b - 6.0 * c) * t * t * t
                        + (6.0 * b + 30.0 * c) * t * t
                        + (-12.0 * b - 48.0 * c) * t
                        + (8.0 * b + 24.0 * c))
                        / 6.0
                }
            }
            PixelFilter::BlackmanHarris { radius } => {
                let p = std::f32::consts::TAU * (a / (2.0 * radius) + 0.5);
                0.35875 - 0.48829 * p.cos() + 0.14128 * (2.0 * p).cos() - 0.01168 * (3.0 * p).cos()
            }
        }
    }
}

/// Bins of the tabulated filter magnitude over `[-radius, radius]`.
const BINS: usize = 256;

/// Places samples by a filter: a piecewise-constant table of `|f|` and its CDF.
#[derive(Clone, Debug)]
pub struct FilterSampler {
    filter: PixelFilter,
    radius: f32,
    /// `|f|` per bin (at its centre).
    magnitude: Vec<f32>,
    /// Running sums of `magnitude`, normalised: `cdf[0] = 0`, `cdf[BINS] = 1`.
    cdf: Vec<f32>,
}

impl FilterSampler {
    /// The sampler of `filter`; `None` for the box filter, whose samples are spread
    /// uniformly over the pixel with weight one (the renderer's plain path).
    pub fn new(filter: PixelFilter) -> Option<FilterSampler> {
        if filter == PixelFilter::Box {
            return None;
        }
        let radius = filter.radius();
        let width = 2.0 * radius / BINS as f32;
        let magnitude: Vec<f32> = (0..BINS)
            .map(|i| filter.eval(-radius + (i as f32 + 0.5) * width).abs())
            .collect();
        let total: f64 = magnitude.iter().map(|&m| f64::from(m)).sum();
        let mut cdf = Vec::with_capacity(BINS + 1);
        let mut run = 0.0f64;
        cdf.push(0.0);
        for &m in &magnitude {
            run += f64::from(m);
            cdf.push((run / total) as f32);
        }
        cdf[BINS] = 1.0;
        Some(FilterSampler {
            filter,
            radius,
            magnitude,
            cdf,
        })
    }

    /// The offset from the pixel centre (pixels, in `[-radius, radius]`) for the uniform
    /// number `u` in `[0, 1)`, and its weight `f / pdf` up to a constant factor.
    #[inline]
    pub fn sample(&self, u: f32) -> (f32, f32) {
        // The bin whose CDF interval holds u (never one of zero mass).
        let i = (self.cdf.partition_point(|&c| c <= u).max(1) - 1).min(BINS - 1);
        let (lo, hi) = (self.cdf[i], self.cdf[i + 1]);
        let t = if hi > lo {
            ((u - lo) / (hi - lo)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let width = 2.0 * self.radius / BINS as f32;
        let x = -self.radius + (i as f32 + t) * width;
        let m = self.magnitude[i];
        let w = if m > 0.0 {
            self.filter.eval(x) / m
        } else {
            0.0
        };
        (x, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILTERS: [PixelFilter; 4] = [
        PixelFilter::Triangle { radius: 2.0 },
        PixelFilter::Gaussian {
            radius: 1.5,
            alpha: 2.0,
        },
        PixelFilter::Mitchell {
            radius: 2.0,
            b: 1.0 / 3.0,
            c: 1.0 / 3.0,
        },
        PixelFilter::BlackmanHarris { radius: 1.5 },
    ];

    #[test]
    fn filters_peak_at_the_centre_and_vanish_at_the_radius() {
        for f in FILTERS {
            let r = f.radius();
            assert!(f.eval(0.0) > 0.0, "{f:?}");
            for k in 1..100 {
                let x = r * k as f32 / 100.0;
                assert!(f.eval(x) <= f.eval(0.0) + 1e-6, "{f:?} at {x}");
                assert_eq!(f.eval(x), f.eval(-x), "{f:?} is even");
            }
            assert!(f.eval(r).abs() < 1e-4, "{f:?} at its radius: {}", f.eval(r));
            assert_eq!(f.eval(r * 1.01), 0.0);
        }
        // Mitchell's negative lobe, and its values at 0 and half the radius.
        let m = FILTERS[2];
        assert!((m.eval(0.0) - (6.0 - 2.0 / 3.0) / 6.0).abs() < 1e-6);
        assert!(m.eval(1.5) < 0.0);
        assert!((m.eval(1.0) - 1.0 / 18.0).abs() < 1e-6);
    }

    #[test]
    fn weighted_samples_integrate_like_the_filter() {
        // E[w g(x)] / E[w] over stratified u equals ∫ f g / ∫ f, for g = x² and a step.
        for f in FILTERS {
            let r = f.radius();
            let s = FilterSampler::new(f).unwrap();
            let n = 100_000;
            let (mut wg, mut ws, mut w_all) = (0.0f64, 0.0f64, 0.0f64);
            for k in 0..n {
                let (x, w) = s.sample((k as f32 + 0.5) / n as f32);
                assert!((-r..=r).contains(&x));
                wg += f64::from(w * x * x);
                ws += f64::from(if x < 0.3 { w } else { 0.0 });
                w_all += f64::from(w);
            }
            let m = 200_000;
            let dx = 2.0 * r as f64 / m as f64;
            let (mut fg, mut fs, mut f_all) = (0.0, 0.0, 0.0);
            for k in 0..m {
                let x = -r as f64 + (k as f64 + 0.5) * dx;
                let v = f64::from(f.eval(x as f32));
                fg += v * x * x;
                fs += if x < 0.3 { v } else { 0.0 };
                f_all += v;
            }
            let moment = (wg / w_all, fg / f_all);
            let step = (ws / w_all, fs / f_all);
            assert!((moment.0 - moment.1).abs() < 1e-3, "{f:?}: {moment:?}");
            assert!((step.0 - step.1).abs() < 1e-3, "{f:?}: {step:?}");
        }
    }

    #[test]
    fn the_box_filter_has_no_table() {
        assert!(FilterSampler::new(PixelFilter::Box).is_none());
    }
}
