//! The one frame loop: for each frame of a [`Job`], run the stage's systems, render the
//! snapshot (in one pass, or in passes of growing sample counts that add to one
//! [`Accum`]), hand the film to a [`Sink`]. The CLI, the watcher (preview and full
//! renders), `bench`, the tests and the benches all call [`render_sequence`], so what is
//! measured is what ships.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use crate::ecs::{Stage, SystemTimings};
use crate::error::{Error, Result};
use crate::film::Film;
use crate::film::View;
use crate::frame::RenderSettings;
use crate::job::Job;
use crate::output::{frame_path, write_atomic};
use crate::render::{Accum, RayStats, render_samples};

/// What happened in one frame: the one record of its timings and rays.
#[derive(Clone, Debug)]
pub struct FrameReport {
    /// Absolute frame number.
    pub frame: u32,
    /// The file written, if the sink writes files.
    pub path: Option<PathBuf>,
    /// Time per system.
    pub systems: SystemTimings,
    /// Time rendering the snapshot.
    pub render: Duration,
    /// Time the sink took (encoding and writing the image).
    pub write: Duration,
    /// Rays traced.
    pub stats: RayStats,
}

impl FrameReport {
    /// Systems, render and sink together.
    pub fn total(&self) -> Duration {
        self.systems.total() + self.render + self.write
    }

    /// Millions of rays per second of render time.
    pub fn mrays_per_s(&self) -> f64 {
        self.stats.total() as f64 / self.render.as_secs_f64().max(1e-9) / 1e6
    }

    /// One summary line.
    pub fn summary(&self) -> String {
        let mut line = format!(
            "frame {:4}  {:7.3} s  {:8.3} Mrays  {:7.2} Mrays/s",
            self.frame,
            self.total().as_secs_f64(),
            self.stats.total() as f64 / 1e6,
            self.mrays_per_s(),
        );
        if let Some(p) = &self.path {
            line += &format!("  -> {}", p.display());
        }
        line
    }
}

/// One pass of a frame: samples `spp_from..spp` of every pixel were added.
#[derive(Clone, Debug)]
pub struct PassReport {
    /// Absolute frame number.
    pub frame: u32,
    /// This pass, from 0.
    pub index: usize,
    /// The frame's passes.
    pub count: usize,
    /// Samples per pixel before this pass.
    pub spp_from: u32,
    /// Samples per pixel after it (the film's).
    pub spp: u32,
    /// Film size.
    pub width: u32,
    /// Film size.
    pub height: u32,
    /// Time rendering this pass.
    pub render: Duration,
    /// Rays this pass traced.
    pub stats: RayStats,
}

impl PassReport {
    /// Whether this is the frame's last pass (its film is the frame's).
    pub fn is_last(&self) -> bool {
        self.index + 1 == self.count
    }

    /// Millions of rays per second of render time.
    pub fn mrays_per_s(&self) -> f64 {
        self.stats.total() as f64 / self.render.as_secs_f64().max(1e-9) / 1e6
    }
}

/// Where finished frames go.
pub trait Sink {
    /// Called once before the first frame, with the settings every frame renders at (a
    /// folder sink tidies its folder here; display sinks take the view transform).
    fn start(&mut self, settings: &RenderSettings) -> Result<()> {
        let _ = settings;
        Ok(())
    }

    /// Sees the film after each pass of a frame, the last one included (then `frame`
    /// follows with the same film). Most sinks take only finished frames.
    fn pass(&mut self, report: &PassReport, film: &Film) -> Result<()> {
        let _ = (report, film);
        Ok(())
    }

    /// Takes the film of `frame`; returns the file it wrote, if any.
    fn frame(&mut self, frame: u32, film: Film) -> Result<Option<PathBuf>>;
}

/// Frames as 8-bit sRGB PNGs (through the settings' view transform) named
/// `frame_NNNN.png` in a folder, written atomically.
#[derive(Clone, Debug)]
pub struct PngFolder(pub PathBuf, pub View);

impl PngFolder {
    /// A sink writing into `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> PngFolder {
        PngFolder(dir.into(), View::default())
    }
}

impl Sink for PngFolder {
    /// Removes temp files left in the folder by an earlier run that was killed.
    fn start(&mut self, settings: &RenderSettings) -> Result<()> {
        self.1 = settings.view;
        crate::output::remove_stale_temps(&self.0, std::time::SystemTime::now());
        Ok(())
    }

    fn frame(&mut self, frame: u32, film: Film) -> Result<Option<PathBuf>> {
        let path = frame_path(&self.0, frame);
        write_png(&path, &film, &self.1)?;
        Ok(Some(path))
    }
}

/// Every frame to one PNG file (the watcher's preview), written atomically.
#[derive(Clone, Debug)]
pub struct PngFile(pub PathBuf, pub View);

impl PngFile {
    /// A sink writing to `path`.
    pub fn new(path: impl Into<PathBuf>) -> PngFile {
        PngFile(path.into(), View::default())
    }
}

impl Sink for PngFile {
    fn start(&mut self, settings: &RenderSettings) -> Result<()> {
        self.1 = settings.view;
        Ok(())
    }

    fn frame(&mut self, _frame: u32, film: Film) -> Result<Option<PathBuf>> {
        write_png(&self.0, &film, &self.1)?;
        Ok(Some(self.0.clone()))
    }
}

/// Frames kept in memory, in the order rendered (tests).
#[derive(Clone, Debug, Default)]
pub struct Films(pub Vec<(u32, Film)>);

impl Sink for Films {
    fn frame(&mut self, frame: u32, film: Film) -> Result<Option<PathBuf>> {
        self.0.push((frame, film));
        Ok(None)
    }
}

/// Frames dropped (benchmarks time the loop without the encoder).
#[derive(Clone, Copy, Debug, Default)]
pub struct Discard;

impl Sink for Discard {
    fn frame(&mut self, _frame: u32, _film: Film) -> Result<Option<PathBuf>> {
        Ok(None)
    }
}

fn write_png(path: &Path, film: &Film, view: &View) -> Result<()> {
    write_atomic(path, &crate::encode::png8(path, film, view)?)
}

fn ignore() {}

static NEVER: AtomicBool = AtomicBool::new(false);

/// Hooks into the loop (progress display, cancellation).
pub struct Hooks<'a> {
    /// Checked before every tile; set to stop early with `Error::Cancelled`.
    pub cancel: &'a AtomicBool,
    /// Called once per finished tile (from worker threads).
    pub tile_done: &'a (dyn Fn() + Sync),
    /// Called before a frame starts.
    pub frame_start: Box<dyn FnMut(u32) + 'a>,
    /// Called before each pass of a frame: frame, pass index, tiles in the pass.
    pub pass_start: Box<dyn FnMut(u32, usize, u64) + 'a>,
    /// Called after each frame is in the sink.
    pub frame_done: Box<dyn FnMut(&FrameReport) + 'a>,
}

impl<'a> Hooks<'a> {
    /// No progress reports; stops early when `cancel` is set.
    pub fn cancel_on(cancel: &'a AtomicBool) -> Hooks<'a> {
        Hooks {
            cancel,
            tile_done: &ignore,
            frame_start: Box::new(|_| {}),
            pass_start: Box::new(|_, _, _| {}),
            frame_done: Box::new(|_| {}),
        }
    }
}

impl Default for Hooks<'_> {
    /// No progress reports, never cancelled.
    fn default() -> Self {
        Hooks::cancel_on(&NEVER)
    }
}

/// Renders the frames of `job` from `stage` into `sink`: the only frame loop. Settings
/// are resolved and validated before the first frame; frames render on the job's pool.
pub fn render_sequence(
    stage: &mut Stage,
    job: &Job,
    sink: &mut (impl Sink + ?Sized),
    mut hooks: Hooks<'_>,
) -> Result<Vec<FrameReport>> {
    let settings = job.settings(stage)?;
    let layers = job.layers(&settings);
    crate::job::check_film_memory_of(settings.width, settings.height, layers, job.thread_count())?;
    let Some(frames) = job.frame_list(&settings) else {
        // A shard with no frames of the list (more shards than frames).
        return Ok(Vec::new());
    };
    // Not `frames.len()`: a range of four billion frames must not reserve its reports.
    let mut reports = Vec::with_capacity(frames.len().min(1024) as usize);
    sink.start(&settings)?;
    let passes = job.passes(settings.spp);
    let tiles = crate::render::tile_count(settings.width, settings.height);
    for frame in frames.iter() {
        (hooks.frame_start)(frame);
        let (snap, systems) = job.install(|| stage.run_frame(frame, &settings))?;
        let mut accum = Accum::with_layers(settings.width, settings.height, layers);
        let mut render = Duration::ZERO;
        let mut stats = RayStats::default();
        let mut film = None;
        for (index, &spp) in passes.iter().enumerate() {
            (hooks.pass_start)(frame, index, tiles);
            let spp_from = accum.spp();
            let start = Instant::now();
            let s = job.install(|| {
                render_samples(&snap, &mut accum, spp, hooks.cancel, hooks.tile_done)
            })?;
            let report = PassReport {
                frame,
                index,
                count: passes.len(),
                spp_from,
                spp,
                width: settings.width,
                height: settings.height,
                render: start.elapsed(),
                stats: s,
            };
            render += report.render;
            stats += s;
            if report.is_last() {
                let f = std::mem::replace(&mut accum, Accum::new(0, 0)).into_film();
                sink.pass(&report, &f)?;
                film = Some(f);
            } else {
                sink.pass(&report, &accum.resolve())?;
            }
        }
        drop(snap);
        let film = film.ok_or_else(|| Error::Internal("a frame of no passes".into()))?;
        let start = Instant::now();
        let path = sink.frame(frame, film)?;
        let report = FrameReport {
            frame,
            path,
            systems,
            render,
            write: start.elapsed(),
            stats,
        };
        (hooks.frame_done)(&report);
        reports.push(report);
    }
    Ok(reports)
}

/// Renders one frame of `stage` at the job's settings into memory: `render_sequence`
/// with an in-memory sink (for tests and tools).
pub fn render_film(stage: &mut Stage, job: &Job, frame: u32) -> Result<(Film, FrameReport)> {
    let job = job.clone().frame(frame)?;
    let mut films = Films::default();
    let mut reports = render_sequence(stage, &job, &mut films, Hooks::default())?;
    match (films.0.pop(), reports.pop()) {
        (Some((_, film)), Some(report)) => Ok((film, report)),
        _ => Err(Error::Internal("a one-frame job rendered no frame".into())),
    }
}
