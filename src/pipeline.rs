//! The one frame loop: for each frame, run the systems, render the snapshot, write the
//! image. The CLI, tests and benches all call [`render_sequence`], so what is measured is
//! what ships.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use std::ops::Range;

use clap::Args;

use crate::ecs::{SystemTimings, run_frame};
use crate::error::{Error, Result};
use crate::film::Film;
use crate::output::{frame_path, write_png_atomic};
use crate::render::{RayStats, render_frame};
use crate::scene::Scene;
use crate::scene::load::validate_settings;

/// What happened in one frame.
#[derive(Clone, Debug)]
pub struct FrameReport {
    /// Absolute frame number.
    pub frame: u32,
    /// The image written.
    pub path: PathBuf,
    /// Time per system.
    pub systems: SystemTimings,
    /// Time rendering the snapshot.
    pub render: Duration,
    /// Time encoding and writing the PNG.
    pub write: Duration,
    /// Rays traced.
    pub stats: RayStats,
}

impl FrameReport {
    /// Millions of rays per second of render time.
    pub fn mrays_per_s(&self) -> f64 {
        self.stats.total() as f64 / self.render.as_secs_f64().max(1e-9) / 1e6
    }

    /// One summary line.
    pub fn summary(&self) -> String {
        let total = self.systems.animate
            + self.systems.bounds
            + self.systems.extract
            + self.systems.accel
            + self.render
            + self.write;
        format!(
            "frame {:4}  {:7.3} s  {:8.3} Mrays  {:7.2} Mrays/s  -> {}",
            self.frame,
            total.as_secs_f64(),
            self.stats.total() as f64 / 1e6,
            self.mrays_per_s(),
            self.path.display()
        )
    }
}

/// Hooks into the loop (progress display, cancellation).
pub struct Hooks<'a> {
    /// Checked before every tile; set to stop early with `Error::Cancelled`.
    pub cancel: &'a AtomicBool,
    /// Called once per finished tile.
    pub tile_done: &'a (dyn Fn() + Sync),
    /// Called before a frame starts.
    pub frame_start: &'a mut dyn FnMut(u32),
    /// Called after each frame is written.
    pub frame_done: &'a mut dyn FnMut(&FrameReport),
}

/// Renders one frame of `scene` to a film (no file written).
pub fn render_to_film(
    scene: &mut Scene,
    frame: u32,
    cancel: &AtomicBool,
) -> Result<(Film, RayStats)> {
    let (snap, _) = run_frame(scene, frame);
    let r = render_frame(&snap, cancel, &|| {})?;
    Ok((r.film, r.stats))
}

/// Renders `scene.settings.frames` into `out_dir` as `frame_NNNN.png`.
pub fn render_sequence(
    scene: &mut Scene,
    out_dir: &Path,
    hooks: Hooks<'_>,
) -> Result<Vec<FrameReport>> {
    let mut reports = Vec::new();
    for frame in scene.settings.frames.clone() {
        (hooks.frame_start)(frame);
        let (snap, systems) = run_frame(scene, frame);
        let start = Instant::now();
        let rendered = render_frame(&snap, hooks.cancel, hooks.tile_done)?;
        let render = start.elapsed();
        let start = Instant::now();
        let path = frame_path(out_dir, frame);
        let bytes = rendered.film.to_srgb8();
        write_png_atomic(&path, rendered.film.width, rendered.film.height, &bytes)?;
        let report = FrameReport {
            frame,
            path,
            systems,
            render,
            write: start.elapsed(),
            stats: rendered.stats,
        };
        (hooks.frame_done)(&report);
        reports.push(report);
    }
    Ok(reports)
}

/// Settings that override the scene file.
#[derive(Debug, Args, Default, Clone)]
pub struct Overrides {
    /// Output folder [default: out/<scene file stem>/].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Frames to render: A..B (half-open), A..=B (inclusive) or N.
    #[arg(long, value_parser = parse_frames, conflicts_with = "frame")]
    pub frames: Option<Range<u32>>,
    /// A single frame.
    #[arg(long)]
    pub frame: Option<u32>,
    /// Image width in pixels.
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels.
    #[arg(long)]
    pub height: Option<u32>,
    /// Samples per pixel.
    #[arg(long)]
    pub spp: Option<u32>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Sampler seed.
    #[arg(long)]
    pub seed: Option<u64>,
}

/// Parses `A..B`, `A..=B` or `N` into a half-open range.
pub fn parse_frames(s: &str) -> std::result::Result<Range<u32>, String> {
    let num = |t: &str| {
        t.trim()
            .parse::<u32>()
            .map_err(|_| format!("invalid frame number {t:?} in {s:?} (expected A..B, A..=B or N)"))
    };
    let r = if let Some((a, b)) = s.split_once("..=") {
        let (a, b) = (num(a)?, num(b)?);
        a..b.checked_add(1).ok_or("frame number too large")?
    } else if let Some((a, b)) = s.split_once("..") {
        num(a)?..num(b)?
    } else {
        let n = num(s)?;
        n..n.checked_add(1).ok_or("frame number too large")?
    };
    if r.start >= r.end {
        return Err(format!("frame range {s:?} is empty"));
    }
    Ok(r)
}

impl Overrides {
    /// Applies the overrides to a loaded scene and validates the result.
    pub fn apply(&self, scene: &mut Scene) -> Result<(), Error> {
        let s = &mut scene.settings;
        if let Some(f) = &self.frames {
            s.frames = f.clone();
        }
        if let Some(f) = self.frame {
            s.frames = f..f
                .checked_add(1)
                .ok_or_else(|| Error::Usage("frame number too large".into()))?;
        }
        if let Some(v) = self.width {
            s.width = v;
        }
        if let Some(v) = self.height {
            s.height = v;
        }
        if let Some(v) = self.spp {
            s.spp = v;
        }
        if let Some(v) = self.seed {
            s.seed = v;
        }
        if self.threads == Some(0) {
            return Err(Error::Usage("--threads must be at least 1".into()));
        }
        validate_settings(&scene.settings, Path::new("command line"))
    }
}
