//! The renderer: reads a [`FrameSnapshot`] and nothing else (it cannot name `hecs`).
//! Tiles are rendered in parallel with rayon; every pixel is a pure function of
//! (seed, frame, pixel, sample), so the image is bit-identical whatever the thread count
//! or tile order.
//!
//! In steps, as pbrt-v4's `ImageTileIntegrator::Render` → `EvaluatePixelSample` → `Li`:
//! [`render_frame`] splits the image into tiles, `render_tile` walks a tile four
//! pixels at a time, `pixel_samples` makes those pixels' camera rays, traces them as
//! packets and hands each hit to the integrator ([`integrator`]) for its radiance.

pub mod integrator;
pub mod stats;

use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use crate::camera::Camera;
use crate::cpu::OnU32x4;
use crate::error::{Error, Result};
use crate::film::{Aovs, Film};
use crate::frame::FrameSnapshot;
use crate::math::Ray4;
use crate::math::{Ray, RayDiff, RayDiff4, Vec2, Vec3, Vec3A};
use crate::sampling::Sampler;
use crate::sampling::filter::FilterSampler;
use crate::sampling::lanes::{Lanes4, Points4, U32x4};
use crate::sampling::sampler::{Dimension, Dimension4};
use crate::shading::Material;
use crate::simd::U32Lanes;
use glam::Vec4;
pub use stats::RayStats;

/// Side of a square tile in pixels.
pub const TILE: u32 = 16;

/// Camera samples whose rays are made together before any is traced.
const BATCH: usize = 16;

/// A rendered frame.
#[derive(Debug)]
pub struct Rendered {
    /// Linear radiance per pixel.
    pub film: Film,
    /// Rays traced.
    pub stats: RayStats,
}

#[derive(Clone, Copy)]
struct Tile {
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
}

fn tiles(width: u32, height: u32) -> Vec<Tile> {
    let mut v = Vec::new();
    for y0 in (0..height).step_by(TILE as usize) {
        for x0 in (0..width).step_by(TILE as usize) {
            v.push(Tile {
                x0,
                y0,
                x1: (x0 + TILE).min(width),
                y1: (y0 + TILE).min(height),
            });
        }
    }
    v
}

/// Number of tiles a frame of this size is split into (for progress bars).
pub fn tile_count(width: u32, height: u32) -> u64 {
    (width.div_ceil(TILE) as u64) * (height.div_ceil(TILE) as u64)
}

/// What a render records per pixel besides its colour.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Layers {
    /// Coverage, as the film's alpha.
    pub alpha: bool,
    /// The first-hit layers ([`Aovs`]).
    pub aovs: bool,
}

impl Layers {
    /// Colour only.
    pub const BEAUTY: Layers = Layers {
        alpha: false,
        aovs: false,
    };
}

/// Bytes per pixel the first-hit layers add while a frame is rendered: their sums (which
/// the tiles add to in place), the resolved layers (52) and their planes being encoded
/// into an EXR (44 as float, and the compressed bytes).
pub const AOV_BYTES_PER_PIXEL: u64 = std::mem::size_of::<AovSum>() as u64 + 52 + 44 + 24;

/// One pixel's first-hit sums (see [`Aovs`] for what they resolve to).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AovSum {
    depth: f32,
    normal: Vec3,
    albedo: Vec3,
    motion: Vec2,
    /// Depth of the nearest first hit so far, and its ids.
    nearest: f32,
    object: u32,
    material: u32,
}

impl AovSum {
    const NONE: AovSum = AovSum {
        depth: 0.0,
        normal: Vec3::ZERO,
        albedo: Vec3::ZERO,
        motion: Vec2::ZERO,
        nearest: f32::INFINITY,
        object: 0,
        material: 0,
    };

    #[inline]
    fn add(&mut self, h: &integrator::FirstHit) {
        self.depth += h.depth;
        self.normal += Vec3::from(h.normal);
        self.albedo += Vec3::from(h.albedo);
        self.motion += h.motion;
        // Strictly nearer: ties keep the earlier sample, so the ids do not depend on how
        // the samples were split into passes.
        if h.depth < self.nearest {
            self.nearest = h.depth;
            self.object = h.object;
            self.material = h.material;
        }
    }
}

/// Per-pixel sums of samples: what a frame's passes add to, so a frame rendered in
/// several passes (the live view's progressive refinement) ends with the same bits as
/// one rendered in one go. Samples are added to each pixel in index order whatever the
/// passes, and [`Accum::resolve`] divides as a one-pass render does.
#[derive(Clone, Debug)]
pub struct Accum {
    width: u32,
    height: u32,
    /// Sum of each pixel's finite samples (negative parts clamped to 0), each times its
    /// filter weight.
    sum: Vec<Vec3A>,
    /// Sum of the filter weights of each pixel's finite samples so far (with the box
    /// filter, their number).
    weight: Vec<f32>,
    /// Each pixel's samples whose camera ray hit a surface (empty: not recorded).
    covered: Vec<u32>,
    /// Each pixel's first-hit sums (empty: not recorded).
    aov: Vec<AovSum>,
    layers: Layers,
    /// Samples per pixel taken so far (the passes so far cover `0..spp`).
    spp: u32,
    /// Whether the samples were placed and weighted by a filter other than the box.
    filtered: bool,
}

impl Accum {
    /// No samples yet, colour only.
    pub fn new(width: u32, height: u32) -> Accum {
        Accum::with_layers(width, height, Layers::BEAUTY)
    }

    /// No samples yet, recording `layers`.
    pub fn with_layers(width: u32, height: u32, layers: Layers) -> Accum {
        let n = width as usize * height as usize;
        let len = |on: bool| if on { n } else { 0 };
        Accum {
            width,
            height,
            sum: vec![Vec3A::ZERO; n],
            weight: vec![0.0; n],
            covered: vec![0; len(layers.alpha || layers.aovs)],
            aov: vec![AovSum::NONE; len(layers.aovs)],
            layers,
            spp: 0,
            filtered: false,
        }
    }

    /// What this accumulator records.
    pub fn layers(&self) -> Layers {
        self.layers
    }

    /// Samples per pixel taken so far.
    pub fn spp(&self) -> u32 {
        self.spp
    }

    /// The image of the samples so far: each pixel's weighted mean over its finite
    /// samples (a box filter over its area, or the frame's filter by the samples' places
    /// and weights, see [`crate::sampling::filter`]).
    pub fn resolve(&self) -> Film {
        let mut pixels = self.sum.clone();
        self.divide(&mut pixels);
        self.film(pixels)
    }

    /// [`Accum::resolve`], reusing the sums' memory.
    pub fn into_film(mut self) -> Film {
        let mut pixels = std::mem::take(&mut self.sum);
        self.divide(&mut pixels);
        self.film(pixels)
    }

    /// The film of resolved `pixels` with this accumulator's coverage and layers.
    fn film(&self, pixels: Vec<Vec3A>) -> Film {
        let mut film = Film::from_pixels(self.width, self.height, pixels);
        let inv_spp = 1.0 / self.spp.max(1) as f32;
        if self.layers.alpha {
            film.alpha = Some(self.covered.iter().map(|&n| n as f32 * inv_spp).collect());
        }
        if !self.aov.is_empty() {
            let n = self.aov.len();
            let mut a = Aovs {
                depth: Vec::with_capacity(n),
                normal: Vec::with_capacity(n),
                albedo: Vec::with_capacity(n),
                motion: Vec::with_capacity(n),
                object: Vec::with_capacity(n),
                material: Vec::with_capacity(n),
            };
            for (s, &hits) in self.aov.iter().zip(&self.covered) {
                let inv_hits = 1.0 / hits.max(1) as f32;
                a.depth.push(if hits == 0 {
                    f32::INFINITY
                } else {
                    s.depth * inv_hits
                });
                a.normal.push(Vec3A::from(s.normal.normalize_or_zero()));
                a.albedo.push(Vec3A::from(s.albedo * inv_spp));
                a.motion.push(s.motion * inv_hits);
                a.object.push(s.object);
                a.material.push(s.material);
            }
            film.aovs = Some(Box::new(a));
        }
        film
    }

    fn divide(&self, pixels: &mut [Vec3A]) {
        if self.filtered {
            // Negative lobes may leave a pixel below zero, or with no weight at all.
            for (p, &w) in pixels.iter_mut().zip(&self.weight) {
                *p = if w > 0.0 {
                    (*p / w).max(Vec3A::ZERO)
                } else {
                    Vec3A::ZERO
                };
            }
            return;
        }
        let spp = self.spp as f32;
        // (No samples yet: every sum is zero, and so is every pixel.)
        let inv_spp = 1.0 / spp.max(1.0);
        for (p, &n) in pixels.iter_mut().zip(&self.weight) {
            *p = if n == spp {
                *p * inv_spp
            } else {
                *p / n.max(1.0)
            };
        }
    }
}

/// Renders one frame on the current rayon pool. `cancel` is checked before each tile;
/// `progress` is called once per finished tile.
pub fn render_frame(
    snap: &FrameSnapshot,
    cancel: &AtomicBool,
    progress: &(dyn Fn() + Sync),
) -> Result<Rendered> {
    let s = &snap.settings;
    let mut accum = Accum::new(s.width, s.height);
    let stats = render_samples(snap, &mut accum, s.spp, cancel, progress)?;
    Ok(Rendered {
        film: accum.into_film(),
        stats,
    })
}

/// Adds samples `accum.spp()..spp` of every pixel to `accum` (one pass of a progressive
/// render; `render_frame` is the one pass `0..spp`), on the current rayon pool. `cancel`
/// is checked before each tile; `progress` is called once per finished tile. Each tile
/// adds to its own pixels of `accum` in place. On cancellation `accum` is emptied (no
/// samples, as [`Accum::with_layers`] makes it): its tiles would have been left with
/// different sample counts.
pub fn render_samples(
    snap: &FrameSnapshot,
    accum: &mut Accum,
    spp: u32,
    cancel: &AtomicBool,
    progress: &(dyn Fn() + Sync),
) -> Result<RayStats> {
    let (w, h) = (snap.settings.width, snap.settings.height);
    if (accum.width, accum.height) != (w, h) || spp < accum.spp {
        return Err(Error::Internal(format!(
            "samples {}..{spp} of a {}x{} film asked of a {w}x{h} frame",
            accum.spp, accum.width, accum.height
        )));
    }
    let first = accum.spp;
    let filter = FilterSampler::new(snap.settings.filter);
    let results: Vec<Option<RayStats>> = accum
        .tile_views()
        .into_par_iter()
        .map(|view| {
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            let stats = render_tile(snap, view, first..spp, filter.as_ref(), cancel)?;
            progress();
            Some(stats)
        })
        .collect();
    if results.iter().any(Option::is_none) {
        accum.clear();
        return Err(Error::Cancelled);
    }
    let mut stats = RayStats::default();
    for s in results.into_iter().flatten() {
        stats += s;
    }
    accum.spp = spp;
    accum.filtered = filter.is_some();
    Ok(stats)
}

/// One tile's pixels of an [`Accum`], a slice per row of each array (`covered` and
/// `aov` empty when the accumulator does not record them), for the tile to add to in
/// place.
struct TileView<'a> {
    tile: Tile,
    sum: Vec<&'a mut [Vec3A]>,
    weight: Vec<&'a mut [f32]>,
    covered: Vec<&'a mut [u32]>,
    aov: Vec<&'a mut [AovSum]>,
}

impl Accum {
    /// Back to no samples, as [`Accum::with_layers`] makes it (in the same memory).
    fn clear(&mut self) {
        self.sum.fill(Vec3A::ZERO);
        self.weight.fill(0.0);
        self.covered.fill(0);
        self.aov.fill(AovSum::NONE);
        (self.spp, self.filtered) = (0, false);
    }

    /// Every tile's pixels (in [`tiles`]' order), split off the arrays row by row.
    fn tile_views(&mut self) -> Vec<TileView<'_>> {
        let (w, h) = (self.width, self.height);
        let tiles = tiles(w, h);
        let across = w.div_ceil(TILE) as usize;
        let (w, n) = (w as usize, tiles.len());
        let Accum {
            sum,
            weight,
            covered,
            aov,
            ..
        } = self;
        let (sum, weight) = (deal(sum, w, across, n), deal(weight, w, across, n));
        let (covered, aov) = (deal(covered, w, across, n), deal(aov, w, across, n));
        tiles
            .into_iter()
            .zip(sum)
            .zip(weight)
            .zip(covered.into_iter().zip(aov))
            .map(|(((tile, sum), weight), (covered, aov))| TileView {
                tile,
                sum,
                weight,
                covered,
                aov,
            })
            .collect()
    }
}

/// The rows of a `w`-pixel-wide image's array `data` dealt out to its `n` tiles
/// (`across` to a row of tiles): row `y`'s part in tile column `c` goes to tile
/// `y / TILE * across + c`. No rows (and no allocation per tile) for an empty array.
fn deal<T>(data: &mut [T], w: usize, across: usize, n: usize) -> Vec<Vec<&mut [T]>> {
    let rows = if data.is_empty() { 0 } else { TILE as usize };
    let mut out: Vec<Vec<&mut [T]>> = (0..n).map(|_| Vec::with_capacity(rows)).collect();
    for (y, row) in data.chunks_mut(w.max(1)).enumerate() {
        for (c, part) in row.chunks_mut(TILE as usize).enumerate() {
            out[y / TILE as usize * across + c].push(part);
        }
    }
    out
}

/// The sums of up to four neighbouring pixels being added to.
struct QuadSums {
    sum: [Vec3A; 4],
    weight: [f32; 4],
    covered: [u32; 4],
    aov: [AovSum; 4],
}

impl QuadSums {
    /// Adds radiance `l` with filter weight `w` to lane `k`, or counts it as dropped if it
    /// is not finite.
    #[inline(always)]
    fn add(&mut self, k: usize, l: Vec3A, w: f32, stats: &mut RayStats) {
        if l.is_finite() {
            self.sum[k] += l.max(Vec3A::ZERO) * w;
            self.weight[k] += w;
        } else {
            stats.non_finite += 1;
        }
    }
}

/// What every camera ray of the frame shares: the film's pixel size, the shutter, the
/// pixel filter and, when the camera does not move, the camera itself.
struct CameraSetup<'f> {
    /// One over the image size in pixels.
    inv: Vec2,
    has_lens: bool,
    time_open: f32,
    shutter: f32,
    /// The camera, when it is the same at every time.
    still: Option<Camera>,
    /// Places and weights samples about the pixel centre (`None`: the box filter).
    filter: Option<&'f FilterSampler>,
    /// When some texture is filtered: camera rays carry differentials this many pixels
    /// wide.
    differentials: Option<f32>,
}

impl<'f> CameraSetup<'f> {
    fn new(snap: &FrameSnapshot, filter: Option<&'f FilterSampler>) -> CameraSetup<'f> {
        let s = &snap.settings;
        CameraSetup {
            inv: Vec2::new(1.0 / s.width as f32, 1.0 / s.height as f32),
            has_lens: snap.camera.has_lens(),
            time_open: snap.time_open,
            shutter: snap.time_close - snap.time_open,
            still: (!snap.camera.is_moving()).then_some(snap.camera.base),
            filter,
            // With the box filter every sample looks textures up over its whole pixel,
            // centred on it: the pixel's exact texture average for a flat surface, at any
            // sample count. Other filters spread samples by their shape: then each looks
            // up a footprint about itself, shrunk with the sample count as pbrt-v4 does.
            differentials: (s.filter_textures
                && snap.materials.iter().any(Material::filters_textures))
            .then(|| match filter {
                None => 1.0,
                Some(_) => (1.0 / (s.spp as f32).sqrt()).max(0.125),
            }),
        }
    }
}

/// Camera rays of one sample index for four pixels: as rays and as a packet, their
/// filter weights, and the camera samples that made them (for their differentials).
#[derive(Clone, Copy)]
struct CameraRays {
    rays: [Ray; 4],
    packet: Ray4,
    weights: Vec4,
    film_x: Vec4,
    film_y: Vec4,
    lens: Points4,
    time: Vec4,
    /// The samples' places in their pixels from the centres (pixels; box filter only).
    offset: Points4,
}

/// Renders samples `samples` of one tile, four neighbouring pixels at a time (see
/// [`pixel_samples`]), adding them to the tile's sums in `view`; `None` if `cancel` was
/// set (checked per row, so a tile of many samples still stops promptly).
fn render_tile(
    snap: &FrameSnapshot,
    view: TileView,
    samples: std::ops::Range<u32>,
    filter: Option<&FilterSampler>,
    cancel: &AtomicBool,
) -> Option<RayStats> {
    let setup = CameraSetup::new(snap, filter);
    let mut scratch = integrator::Scratch::new(snap.lights.len());
    let TileView {
        tile,
        mut sum,
        mut weight,
        mut covered,
        mut aov,
    } = view;
    let (cover, aovs) = (!covered.is_empty(), !aov.is_empty());
    let blank = Ray::new(Vec3A::ZERO, Vec3A::Z, 0.0);
    let mut batch: [CameraRays; BATCH] = [CameraRays {
        rays: [blank; 4],
        packet: Ray4::new([(Vec3A::ZERO, Vec3A::Z, 0.0); 4]),
        weights: Vec4::ONE,
        film_x: Vec4::ZERO,
        film_y: Vec4::ZERO,
        lens: Points4::ZERO,
        time: Vec4::ZERO,
        offset: Points4::ZERO,
    }; BATCH];
    for (r, y) in (tile.y0..tile.y1).enumerate() {
        if cancel.load(Ordering::Relaxed) {
            return None;
        }
        for x0 in (tile.x0..tile.x1).step_by(4) {
            let lanes = (tile.x1 - x0).min(4) as usize;
            let at = (x0 - tile.x0) as usize;
            let px = at..at + lanes;
            let mut q = QuadSums {
                sum: [Vec3A::ZERO; 4],
                weight: [0.0; 4],
                covered: [0; 4],
                aov: [AovSum::NONE; 4],
            };
            q.sum[..lanes].copy_from_slice(&sum[r][px.clone()]);
            q.weight[..lanes].copy_from_slice(&weight[r][px.clone()]);
            if cover {
                q.covered[..lanes].copy_from_slice(&covered[r][px.clone()]);
            }
            if aovs {
                q.aov[..lanes].copy_from_slice(&aov[r][px.clone()]);
            }
            let quad = Quad { x0, y, lanes };
            pixel_samples(
                snap,
                &setup,
                quad,
                samples.clone(),
                &mut q,
                (cover, aovs),
                &mut batch,
                &mut scratch,
            );
            sum[r][px.clone()].copy_from_slice(&q.sum[..lanes]);
            weight[r][px.clone()].copy_from_slice(&q.weight[..lanes]);
            if cover {
                covered[r][px.clone()].copy_from_slice(&q.covered[..lanes]);
            }
            if aovs {
                aov[r][px].copy_from_slice(&q.aov[..lanes]);
            }
        }
    }
    Some(scratch.stats)
}

/// Up to four neighbouring pixels of a row: `lanes` (1 to 4) pixels from `(x0, y)`
/// rightwards.
#[derive(Clone, Copy)]
struct Quad {
    x0: u32,
    y: u32,
    lanes: usize,
}

/// Adds samples `samples` of the pixels of `quad` to their sums and finite-sample
/// counts: their camera rays for each sample index are made together (independent
/// arithmetic chains overlap) and traced as one packet (coherent rays share the BVH
/// traversal); each is then shaded on its own, or, where all four hit one unmoving
/// plane, with their shading points made together ([`integrator::shade_camera_quad`]).
/// With `cover`, the samples whose camera ray hits are counted, and with `aovs` their
/// first hits recorded. `batch` is the tile's scratch for camera rays.
#[allow(clippy::too_many_arguments)]
fn pixel_samples(
    snap: &FrameSnapshot,
    setup: &CameraSetup,
    quad: Quad,
    samples: std::ops::Range<u32>,
    q: &mut QuadSums,
    (cover, aovs): (bool, bool),
    batch: &mut [CameraRays; BATCH],
    scratch: &mut integrator::Scratch,
) {
    let s = &snap.settings;
    let Quad { x0, y, lanes } = quad;
    // The camera's dimensions (film, lens, time) are scrambled alike for all of a pixel's
    // samples: their seeds are computed once per pixel. Lens and time keep their
    // dimensions even when unused (a pinhole, a closed shutter), so the rest of the sample
    // does not depend on them. Missing lanes (a tile edge) repeat the last pixel and are
    // not shaded.
    let px: [u32; 4] = std::array::from_fn(|k| x0 + (k.min(lanes - 1)) as u32);
    let key4 = Sampler::pixel_keys4(s.seed, snap.frame, px, y);
    let keys = key4.to_array();
    let dims = CameraDims {
        film: Dimension4::of_pixels(key4, 0),
        lens: setup.has_lens.then(|| Dimension4::of_pixels(key4, 1)),
        time: (setup.shutter > 0.0).then(|| Dimension4::of_pixels(key4, 2)),
        x_px: Vec4::from_array(px.map(|x| x as f32)),
        y_px: Vec4::splat(y as f32),
    };
    for first in samples.clone().step_by(BATCH) {
        let count = (samples.end - first).min(BATCH as u32) as usize;
        // A batch of samples' camera rays made in one loop, then traced: the scrambles
        // are long dependency chains, which overlap only when several samples' chains are
        // in flight together.
        crate::cpu::with_u32x4(CameraBatch {
            snap,
            setup,
            dims: &dims,
            first,
            out: &mut batch[..count],
        });
        for (b, made) in batch[..count].iter().enumerate() {
            let i = first + b as u32;
            let (rays, weights) = (&made.rays, made.weights);
            let hits = snap.geometry.intersect4_packet(rays, made.packet);
            let sampler = |k: usize| Sampler::for_pixel(keys[k], i).at_dimension(3);
            // A whole quad on one still plane (and no first hits to record): its shading
            // points are made together.
            let quad = if lanes == 4 && !aovs {
                let diffs = setup.differentials.map(|scale| {
                    move |o: &[Vec4; 3], d: &[Vec4; 3]| {
                        camera_diffs4(snap, setup, made, o, d, scale)
                    }
                });
                integrator::shade_camera_quad(snap, rays, &hits, diffs, sampler, scratch)
            } else {
                None
            };
            if let Some(ls) = quad {
                for (k, l) in ls.into_iter().enumerate() {
                    if cover {
                        q.covered[k] += 1;
                    }
                    q.add(k, l, weights[k], &mut scratch.stats);
                }
                continue;
            }
            for k in 0..lanes {
                let mut lane_sampler = sampler(k);
                let diff = match (&hits[k], setup.differentials) {
                    (Some(_), Some(scale)) => Some(camera_diff(snap, setup, made, k, scale)),
                    _ => None,
                };
                let diff = diff.as_ref();
                let l = match &hits[k] {
                    // (Recording first hits implies recording coverage.)
                    Some(hit) if aovs => {
                        q.covered[k] += 1;
                        let (l, first) = integrator::shade_camera_ray_recorded(
                            snap,
                            &rays[k],
                            diff,
                            hit,
                            &mut lane_sampler,
                            scratch,
                        );
                        q.aov[k].add(&first);
                        l
                    }
                    // A transparent film: a camera ray that misses adds no colour.
                    None if s.alpha => {
                        scratch.stats.camera += 1;
                        q.weight[k] += weights[k];
                        continue;
                    }
                    hit => {
                        if cover && hit.is_some() {
                            q.covered[k] += 1;
                        }
                        integrator::shade_camera_ray(
                            snap,
                            &rays[k],
                            diff,
                            *hit,
                            &mut lane_sampler,
                            scratch,
                        )
                    }
                };
                q.add(k, l, weights[k], &mut scratch.stats);
            }
        }
    }
}

/// The camera's sample dimensions of four pixels (in lanes `L`), and the pixels'
/// coordinates.
struct CameraDims<L = U32x4> {
    film: Dimension<L>,
    lens: Option<Dimension<L>>,
    time: Option<Dimension<L>>,
    x_px: Vec4,
    y_px: Vec4,
}

/// The camera rays of a batch of samples of four pixels: samples `first..` into `out`,
/// as [`crate::cpu::with_u32x4`] runs it (the sampler's scrambles in the CPU's best
/// form of four integer lanes).
struct CameraBatch<'a> {
    snap: &'a FrameSnapshot,
    setup: &'a CameraSetup<'a>,
    dims: &'a CameraDims,
    first: u32,
    out: &'a mut [CameraRays],
}

impl OnU32x4 for CameraBatch<'_> {
    type Out = ();

    #[inline(always)]
    fn run<L: Lanes4>(self) {
        let d = self.dims;
        let dims = CameraDims::<L> {
            film: d.film.to_lanes(),
            lens: d.lens.map(Dimension4::to_lanes),
            time: d.time.map(Dimension4::to_lanes),
            x_px: d.x_px,
            y_px: d.y_px,
        };
        for (b, made) in self.out.iter_mut().enumerate() {
            *made = camera_rays(self.snap, self.setup, &dims, self.first + b as u32);
        }
    }
}

/// The camera rays of sample `i` of the four pixels of `dims`.
#[inline(always)]
fn camera_rays<L: U32Lanes<Float = Vec4>>(
    snap: &FrameSnapshot,
    setup: &CameraSetup,
    dims: &CameraDims<L>,
    i: u32,
) -> CameraRays {
    let film_u = dims.film.points(i);
    // `match`, not closures: this runs in `with_u32x4`'s AVX2 function (see `cpu.rs`).
    let lens_u = match &dims.lens {
        Some(d) => d.points(i),
        None => Points4::ZERO,
    };
    let time = match &dims.time {
        Some(d) => Vec4::splat(setup.time_open) + Vec4::splat(setup.shutter) * d.points(i).x,
        None => Vec4::splat(setup.time_open),
    };
    let (film_x, film_y, weights) = match setup.filter {
        None => (
            (dims.x_px + film_u.x) * Vec4::splat(setup.inv.x),
            (dims.y_px + film_u.y) * Vec4::splat(setup.inv.y),
            Vec4::ONE,
        ),
        Some(f) => {
            // Offsets from the pixel centre by the filter's shape, and their weights.
            let (mut dx, mut dy, mut w) = ([0.0; 4], [0.0; 4], [0.0; 4]);
            for k in 0..4 {
                let (x, wx) = f.sample(film_u.x[k]);
                let (y, wy) = f.sample(film_u.y[k]);
                (dx[k], dy[k], w[k]) = (x, y, wx * wy);
            }
            let half = Vec4::splat(0.5);
            (
                (dims.x_px + half + Vec4::from_array(dx)) * Vec4::splat(setup.inv.x),
                (dims.y_px + half + Vec4::from_array(dy)) * Vec4::splat(setup.inv.y),
                Vec4::from_array(w),
            )
        }
    };
    let (rays, packet) = match &setup.still {
        Some(c) => c.generate_rays4(film_x, film_y, lens_u, time),
        None => {
            let rays: [Ray; 4] = std::array::from_fn(|k| {
                let film = Vec2::new(film_x[k], film_y[k]);
                snap.camera
                    .at(time[k])
                    .generate_ray(film, lens_u.get(k), time[k])
            });
            (rays, Ray4::new(rays.map(|r| (r.origin, r.dir, r.t_max))))
        }
    };
    let half = Vec4::splat(0.5);
    CameraRays {
        rays,
        packet,
        weights,
        film_x,
        film_y,
        lens: lens_u,
        time,
        offset: match setup.filter {
            None => Points4 {
                x: film_u.x - half,
                y: film_u.y - half,
            },
            Some(_) => Points4::ZERO,
        },
    }
}

/// [`camera_diff`] of all four lanes of `made`, in lanes (`o` and `d`: the rays'
/// origins and directions per axis): a still camera's closed forms lane by lane (the
/// same operations), else [`camera_diff`] lane by lane.
#[inline(always)]
fn camera_diffs4(
    snap: &FrameSnapshot,
    setup: &CameraSetup,
    made: &CameraRays,
    o: &[Vec4; 3],
    d: &[Vec4; 3],
    scale: f32,
) -> RayDiff4 {
    let step = Vec2::new(setup.inv.x * scale, setup.inv.y * scale);
    match setup
        .still
        .as_ref()
        .and_then(|c| c.differentials4(o, d, step))
    {
        Some([(rx_origin, rx_dir), (ry_origin, ry_dir)]) => RayDiff4 {
            rx_origin,
            rx_dir,
            ry_origin,
            ry_dir,
            offset: [made.offset.x, made.offset.y].map(|c| c / Vec4::splat(scale)),
        },
        None => RayDiff4::of(&[0, 1, 2, 3].map(|k| camera_diff(snap, setup, made, k, scale))),
    }
}

/// The differentials of camera ray `k` of `made`: the rays of the same lens point and
/// time through film points `scale` pixels to the right and down (pbrt-v4 shrinks them
/// with the sample count, as the pixel's samples already average its area).
#[inline(never)]
fn camera_diff(
    snap: &FrameSnapshot,
    setup: &CameraSetup,
    made: &CameraRays,
    k: usize,
    scale: f32,
) -> RayDiff {
    let t = made.time[k];
    // By reference: a camera is a dozen vectors.
    let moved;
    let camera = match &setup.still {
        Some(c) => c,
        None => {
            moved = snap.camera.at(t);
            &moved
        }
    };
    let film = Vec2::new(made.film_x[k], made.film_y[k]);
    let step = Vec2::new(setup.inv.x * scale, setup.inv.y * scale);
    let ray = &made.rays[k];
    let [(rx_origin, rx_dir), (ry_origin, ry_dir)] =
        camera.differentials(ray, film, made.lens.get(k), step);
    RayDiff {
        rx_origin,
        rx_dir,
        ry_origin,
        ry_dir,
        offset: made.offset.get(k) / scale,
    }
}

/// Checks that a quad's camera differentials in lanes are each lane's [`camera_diff`],
/// bit for bit, for the camera of `snap` (a frame with a filtered texture), over 25
/// quads of camera samples (`lane_checks` calls it on cameras of each kind).
#[cfg(test)]
pub(crate) fn check_camera_diffs4(snap: &FrameSnapshot, label: &str) {
    use crate::math::to_lanes3;
    let bits = |d: &RayDiff4| {
        let mut v = vec![];
        for a in [d.rx_origin, d.rx_dir, d.ry_origin, d.ry_dir] {
            v.extend(a.iter().flat_map(|l| l.to_array().map(f32::to_bits)));
        }
        v.extend(d.offset.iter().flat_map(|l| l.to_array().map(f32::to_bits)));
        v
    };
    let setup = CameraSetup::new(snap, None);
    let scale = setup.differentials.expect("a filtered texture");
    assert_eq!(setup.still.is_some(), !snap.camera.is_moving(), "{label}");
    let (open, shutter) = (snap.time_open, snap.time_close - snap.time_open);
    for i in 0..25 {
        let f = |k: usize, a: f32| ((i * 4 + k) as f32 * a).fract();
        let points = |a: f32, b: f32| {
            Points4::from_points(std::array::from_fn(|k| Vec2::new(f(k, a), f(k, b))))
        };
        let (film, lens) = (points(0.618_034, 0.414_214), points(0.732_051, 0.236_068));
        let time = Vec4::from_array(std::array::from_fn(|k| open + f(k, 0.7) * shutter));
        let rays: [Ray; 4] = std::array::from_fn(|k| {
            let t = time[k];
            snap.camera.at(t).generate_ray(film.get(k), lens.get(k), t)
        });
        let made = CameraRays {
            rays,
            packet: Ray4::new(rays.map(|r| (r.origin, r.dir, r.t_max))),
            weights: Vec4::ONE,
            film_x: film.x,
            film_y: film.y,
            lens,
            time,
            offset: points(0.3, 0.9),
        };
        let (o, d) = (
            to_lanes3(rays.map(|r| r.origin)),
            to_lanes3(rays.map(|r| r.dir)),
        );
        let lanes = camera_diffs4(snap, &setup, &made, &o, &d, scale);
        let alone = [0, 1, 2, 3].map(|k| camera_diff(snap, &setup, &made, k, scale));
        assert_eq!(bits(&lanes), bits(&RayDiff4::of(&alone)), "{label}");
    }
}
