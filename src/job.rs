//! A job: what to render of a stage, resolved and validated once, before any frame is
//! rendered. The command line turns its arguments into a [`Job`] (as ripgrep turns flags
//! into its high-level arguments); the watcher, `bench`, tests and benches build theirs
//! in code. Only [`pipeline::render_sequence`](crate::pipeline::render_sequence) reads it.

use std::num::NonZeroUsize;
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;

use crate::ecs::Stage;
use crate::error::{Error, Result};
use crate::film::ToneCurve;
use crate::frame::RenderSettings;
use crate::frames::{FrameList, Shard};
use crate::render::Layers;
use crate::scene::load::validate_settings;

/// What to render: frames and setting overrides (`None`: the scene's own), and the
/// worker threads.
#[derive(Clone, Debug, Default)]
pub struct Job {
    /// Frames to render.
    pub frames: Option<FrameList>,
    /// Which part of the frames this process renders, when several share them.
    pub shard: Option<Shard>,
    /// Image width in pixels.
    pub width: Option<u32>,
    /// Image height in pixels.
    pub height: Option<u32>,
    /// Samples per pixel.
    pub spp: Option<u32>,
    /// Sampler seed.
    pub seed: Option<u64>,
    /// The pool the frames render on; `None`: the current rayon pool.
    pub pool: Option<Arc<rayon::ThreadPool>>,
    /// Render each frame in passes of growing sample counts (1, 4, 16, … samples per
    /// pixel, then the frame's), each shown to the sink: the live view's progressive
    /// refinement. The frame's film has the same bits either way.
    pub progressive: bool,
    /// A transparent film with coverage ([`RenderSettings::alpha`]); `None`: the scene's.
    pub alpha: Option<bool>,
    /// Exposure of display images in stops; `None`: the scene's.
    pub exposure: Option<f32>,
    /// Tone curve of display images; `None`: the scene's.
    pub curve: Option<ToneCurve>,
    /// Record the first-hit layers (depth, normal, albedo, motion, ids) in each film.
    pub aovs: bool,
}

impl Job {
    /// The scene's own settings, all frames, on the current pool.
    pub fn new() -> Job {
        Job::default()
    }

    /// This job rendering only `frame`.
    pub fn frame(mut self, frame: u32) -> Result<Job> {
        single_frame(frame)?;
        self.frames = Some(FrameList::single(frame));
        Ok(self)
    }

    /// This job at `width` x `height` pixels.
    pub fn size(mut self, width: u32, height: u32) -> Job {
        self.width = Some(width);
        self.height = Some(height);
        self
    }

    /// This job at `spp` samples per pixel.
    pub fn spp(mut self, spp: u32) -> Job {
        self.spp = Some(spp);
        self
    }

    /// This job rendering each frame in passes ([`Job::progressive`]).
    pub fn progressive(mut self, on: bool) -> Job {
        self.progressive = on;
        self
    }

    /// The samples per pixel reached after each pass of a frame of `spp` samples: just
    /// `[spp]`, or when progressive 1, 4, 16, … (each four times the last) below `spp`,
    /// then `spp`.
    pub fn passes(&self, spp: u32) -> Vec<u32> {
        let mut v = Vec::new();
        if self.progressive {
            let mut n = 1u32;
            while n < spp {
                v.push(n);
                n = n.saturating_mul(4);
            }
        }
        v.push(spp);
        v
    }

    /// This job on its own pool of `threads` worker threads.
    pub fn threads(mut self, threads: NonZeroUsize) -> Result<Job> {
        self.pool = Some(Arc::new(thread_pool(Some(threads))?));
        Ok(self)
    }

    /// The settings the job renders `stage` with: the scene's, overridden and validated
    /// (errors name the command line as their source).
    pub fn settings(&self, stage: &Stage) -> Result<RenderSettings> {
        let mut s = stage.settings().clone();
        if let Some(f) = &self.frames {
            s.frames = f.bounds();
        }
        s.width = self.width.unwrap_or(s.width);
        s.height = self.height.unwrap_or(s.height);
        s.spp = self.spp.unwrap_or(s.spp);
        s.seed = self.seed.unwrap_or(s.seed);
        s.alpha = self.alpha.unwrap_or(s.alpha);
        s.view.exposure = self.exposure.unwrap_or(s.view.exposure);
        s.view.curve = self.curve.unwrap_or(s.view.curve);
        validate_settings(&s, Path::new("command line"))?;
        Ok(s)
    }

    /// The frames this job renders of a stage rendered with `settings` (from
    /// [`Job::settings`]): its list or the scene's range, then its shard's part of that;
    /// `None` if its shard has no frames.
    pub fn frame_list(&self, settings: &RenderSettings) -> Option<FrameList> {
        let all = self
            .frames
            .clone()
            .unwrap_or_else(|| FrameList::range(settings.frames.clone()));
        match self.shard {
            Some(shard) => all.shard(shard),
            None => Some(all),
        }
    }

    /// The quick preview of this job for `stage`: its first frame at a quarter of its
    /// resolution and 1 sample per pixel, on the same pool.
    pub fn preview(&self, stage: &Stage) -> Result<Job> {
        let s = self.settings(stage)?;
        let first = self.frame_list(&s).map_or(s.frames.start, |f| f.first());
        Ok(Job {
            frames: Some(FrameList::single(first)),
            shard: None,
            width: Some((s.width / 4).max(1)),
            height: Some((s.height / 4).max(1)),
            spp: Some(1),
            seed: Some(s.seed),
            pool: self.pool.clone(),
            progressive: false,
            alpha: self.alpha,
            exposure: self.exposure,
            curve: self.curve,
            aovs: false,
        })
    }

    /// Runs `f` on the job's pool (or the current one).
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.pool {
            Some(pool) => pool.install(f),
            None => f(),
        }
    }

    /// What the job's films record besides colour, for frames of `settings`.
    pub fn layers(&self, settings: &RenderSettings) -> Layers {
        Layers {
            alpha: settings.alpha,
            aovs: self.aovs,
        }
    }

    /// Worker threads the job's frames render on.
    pub fn thread_count(&self) -> usize {
        self.install(rayon::current_num_threads)
    }
}

/// `frame..frame + 1` (an error for the one frame number with no end).
fn single_frame(frame: u32) -> Result<Range<u32>> {
    let end = frame
        .checked_add(1)
        .ok_or_else(|| Error::Usage(format!("frame number {frame} is too large")))?;
    Ok(frame..end)
}

/// Most worker threads per core a job may ask for (more only add memory and switching).
pub const MAX_THREADS_PER_CORE: usize = 16;

/// The one builder of worker thread pools (the CLI, the watcher and `bench` all use it):
/// `threads` workers (at most [`MAX_THREADS_PER_CORE`] per core), or one per core.
pub fn thread_pool(threads: Option<NonZeroUsize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        let cores = std::thread::available_parallelism().map_or(1, NonZeroUsize::get);
        let max = MAX_THREADS_PER_CORE * cores;
        if n.get() > max {
            return Err(Error::Usage(format!(
                "--threads {n} is more than {MAX_THREADS_PER_CORE} per core ({cores} core(s) here: at most {max})"
            )));
        }
        b = b.num_threads(n.get());
    }
    b.build().map_err(|e| Error::ThreadPool(e.to_string()))
}

/// Bytes a frame needs per pixel while it is rendered and written: the per-pixel sums
/// and sample weights the tiles add to in place (20, and about 2 for the tiles' lists of
/// their row slices); then the film made from the sums in place (16), its 8-bit encoding
/// (3) and the PNG being compressed (about 3); when progressive, the sums (20) stay
/// beside each pass's film while it is encoded. Rounded up from those 42.
pub const FILM_BYTES_PER_PIXEL: u64 = 44;

/// Memory a render needs whatever its size: each worker's allocator arena (glibc
/// reserves 64 MiB of address space per thread) and the process's own.
pub const RENDER_BYTES_PER_THREAD: u64 = 64 << 20;

/// Refuses, before any work, a frame whose film would not fit: the estimate of
/// [`FILM_BYTES_PER_PIXEL`] against `KINESCOPE_MAX_FILM_BYTES` when set, else against
/// the memory available to this process (free memory, and its address-space limit).
pub fn check_film_memory(width: u32, height: u32, threads: usize) -> Result<()> {
    check_film_memory_of(width, height, Layers::BEAUTY, threads)
}

/// [`check_film_memory`] for films recording `layers` (coverage and the first-hit
/// layers add to the estimate).
pub fn check_film_memory_of(width: u32, height: u32, layers: Layers, threads: usize) -> Result<()> {
    use crate::scene::{ENV_MAX_FILM_BYTES, ResourceLimits, human_bytes};
    // Coverage: its counts and the resolved alpha.
    let coverage = if layers.alpha || layers.aovs { 8 } else { 0 };
    let aovs = if layers.aovs {
        crate::render::AOV_BYTES_PER_PIXEL
    } else {
        0
    };
    let per_pixel = FILM_BYTES_PER_PIXEL + coverage + aovs;
    let need = u64::from(width) * u64::from(height) * per_pixel
        + (threads as u64 + 1) * RENDER_BYTES_PER_THREAD;
    let (limit, what) = match ResourceLimits::from_env()?.film_bytes {
        Some(l) => (l, format!("the limit {ENV_MAX_FILM_BYTES} sets")),
        None => match memory_available() {
            Some(a) => (a, "the memory available".to_string()),
            None => return Ok(()),
        },
    };
    if need > limit {
        return Err(Error::Usage(format!(
            "a {width}x{height} frame needs about {} of memory, more than {what} ({}): render it smaller, free memory, or set {ENV_MAX_FILM_BYTES}=<bytes>",
            human_bytes(need),
            human_bytes(limit)
        )));
    }
    Ok(())
}

/// Memory this process can still take: the smaller of the system's available memory and
/// the room left under its address-space limit (`ulimit -v`, `prlimit --as`). `None`
/// where neither is known (not Linux).
pub fn memory_available() -> Option<u64> {
    let field = |text: &str, key: &str| -> Option<u64> {
        let line = text.lines().find(|l| l.starts_with(key))?;
        let kib: u64 = line[key.len()..].split_whitespace().next()?.parse().ok()?;
        Some(kib * 1024)
    };
    let free = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| field(&t, "MemAvailable:"));
    let room = (|| {
        let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
        let line = limits
            .lines()
            .find(|l| l.starts_with("Max address space"))?;
        let soft: u64 = line["Max address space".len()..]
            .split_whitespace()
            .next()?
            .parse()
            .ok()?;
        let status = std::fs::read_to_string("/proc/self/status").ok()?;
        Some(soft.saturating_sub(field(&status, "VmSize:")?))
    })();
    match (free, room) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}
