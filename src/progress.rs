//! Progress of a sequence render, as the user asked to see it: a bar on a terminal
//! ("frame 12/48", tiles, elapsed and the sequence's ETA), a line at most every
//! [`LOG_EVERY`] on a log (stderr not a terminal, as on a farm), nothing (`--quiet`), or
//! one JSON object per line on stdout (`--json`) for log parsers. Only the CLI uses it;
//! the frame loop reports through [`Hooks`](crate::pipeline::Hooks).

use std::io::Write;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use crate::pipeline::FrameReport;

/// The least time between two progress lines on a log, unless the environment variable
/// [`ENV_PROGRESS_EVERY`] gives another (in seconds).
pub const LOG_EVERY: Duration = Duration::from_secs(5);

/// The environment variable that sets the time between progress lines on a log.
pub const ENV_PROGRESS_EVERY: &str = "KINESCOPE_PROGRESS_EVERY";

/// The time between progress lines on a log: [`ENV_PROGRESS_EVERY`]'s, or
/// [`LOG_EVERY`] with a warning when it is not a number of seconds.
fn log_every() -> (Duration, Option<String>) {
    let Ok(v) = std::env::var(ENV_PROGRESS_EVERY) else {
        return (LOG_EVERY, None);
    };
    match v.trim().parse::<f64>() {
        Ok(s) if s.is_finite() && (0.0..=1e9).contains(&s) => (Duration::from_secs_f64(s), None),
        _ => (
            LOG_EVERY,
            Some(format!(
                "{ENV_PROGRESS_EVERY}={}: not a number of seconds, {} s used",
                crate::error::clip(&v, 48),
                LOG_EVERY.as_secs()
            )),
        ),
    }
}

/// The least time between two JSON progress events.
pub const JSON_EVERY: Duration = Duration::from_secs(1);

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// A bar on stderr (a terminal).
    Bar,
    /// Plain lines on stderr, throttled (a log file).
    Log,
    /// Nothing but errors.
    Quiet,
    /// JSON lines on stdout.
    Json,
}

/// The progress of one sequence: `frames` frames of `tiles` tiles each.
pub struct Progress {
    mode: Mode,
    frames: u64,
    tiles: u64,
    start: Instant,
    /// Tiles finished in the sequence (all frames).
    done: AtomicU64,
    /// The frame being rendered and its place in the sequence (from 1).
    current: Mutex<(u32, u64)>,
    /// When the last throttled line went out.
    last: Mutex<Instant>,
    /// The least time between two lines.
    every: Duration,
    /// Why [`ENV_PROGRESS_EVERY`] was not used, if it was set and was not.
    warning: Option<String>,
    bar: ProgressBar,
}

impl Progress {
    /// Progress of `frames` frames of `tiles` tiles each.
    pub fn new(mode: Mode, frames: u64, tiles: u64) -> Progress {
        let bar = if mode == Mode::Bar {
            ProgressBar::new(frames * tiles)
        } else {
            ProgressBar::hidden()
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta_precise}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        let now = Instant::now();
        let (every, warning) = match mode {
            Mode::Json => (JSON_EVERY, None),
            Mode::Log => log_every(),
            Mode::Bar | Mode::Quiet => (LOG_EVERY, None),
        };
        Progress {
            mode,
            frames,
            tiles,
            start: now,
            done: AtomicU64::new(0),
            current: Mutex::new((0, 0)),
            last: Mutex::new(now),
            every,
            warning,
            bar,
        }
    }

    /// The mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// A warning about the progress settings of the environment, if any.
    pub fn setting_warning(&self) -> Option<&str> {
        self.warning.as_deref()
    }

    fn json(&self, value: serde_json::Value) {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{value}").and_then(|()| out.flush());
    }

    /// Seconds to the end of the sequence at the rate so far (`None` before any tile).
    fn eta(&self, done: u64) -> Option<f64> {
        let total = self.frames * self.tiles;
        let elapsed = self.start.elapsed().as_secs_f64();
        (done > 0).then(|| elapsed / done as f64 * total.saturating_sub(done) as f64)
    }

    /// The sequence starts (JSON only says so).
    pub fn begin(&self, info: serde_json::Value) {
        if self.mode == Mode::Json {
            let mut v = json!({"event": "start", "frames": self.frames});
            if let (Some(o), serde_json::Value::Object(i)) = (v.as_object_mut(), info) {
                o.extend(i);
            }
            self.json(v);
        }
    }

    /// Frame `frame`, the `index`-th of the sequence (from 1), starts.
    pub fn frame_start(&self, frame: u32, index: u64) {
        *self.current.lock().unwrap_or_else(|p| p.into_inner()) = (frame, index);
        match self.mode {
            Mode::Bar => self
                .bar
                .set_prefix(format!("frame {index}/{} ({frame})", self.frames)),
            Mode::Json => self.json(json!({
                "event": "frame_start", "frame": frame, "index": index, "of": self.frames,
            })),
            Mode::Log | Mode::Quiet => {}
        }
    }

    /// A tile finished (from worker threads).
    pub fn tile(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        match self.mode {
            Mode::Bar => {
                self.bar.inc(1);
                return;
            }
            Mode::Quiet => return,
            Mode::Log | Mode::Json => {}
        }
        // One thread prints; the others go on at once.
        let Ok(mut last) = self.last.try_lock() else {
            return;
        };
        if last.elapsed() < self.every {
            return;
        }
        *last = Instant::now();
        drop(last);
        let (frame, index) = *self.current.lock().unwrap_or_else(|p| p.into_inner());
        let tiles_in_frame = done - (index.max(1) - 1) * self.tiles;
        let elapsed = self.start.elapsed().as_secs_f64();
        let eta = self.eta(done);
        if self.mode == Mode::Json {
            self.json(json!({
                "event": "progress", "frame": frame, "index": index, "of": self.frames,
                "tiles_done": tiles_in_frame.min(self.tiles), "tiles": self.tiles,
                "elapsed_s": round3(elapsed), "eta_s": eta.map(round3),
            }));
        } else {
            crate::cli::warn(format_args!(
                "frame {index}/{} ({frame}): {:.0}% of its tiles, {} elapsed, eta {}",
                self.frames,
                100.0 * tiles_in_frame.min(self.tiles) as f64 / self.tiles.max(1) as f64,
                clock(elapsed),
                eta.map_or("-".into(), clock),
            ));
        }
    }

    /// A frame is written.
    pub fn frame_done(&self, r: &FrameReport, files: &[String]) {
        let (_, index) = *self.current.lock().unwrap_or_else(|p| p.into_inner());
        // A frame's tiles all count once it is done (a cancelled pass never gets here).
        self.done.store(index * self.tiles, Ordering::Relaxed);
        // The summary names the first file; the others follow by name.
        let mut line = r.summary();
        for f in files.iter().skip(1) {
            let name = std::path::Path::new(f)
                .file_name()
                .map(|n| n.to_string_lossy());
            line += &format!(", {}", name.unwrap_or_default());
        }
        match self.mode {
            Mode::Bar => {
                self.bar.set_position(index * self.tiles);
                self.bar.println(line);
            }
            Mode::Log => crate::cli::say(format_args!("{line}\n")),
            Mode::Quiet => {}
            Mode::Json => self.json(json!({
                "event": "frame_done", "frame": r.frame, "index": index, "of": self.frames,
                "files": files, "seconds": round3(r.total().as_secs_f64()),
                "render_s": round3(r.render.as_secs_f64()), "rays": r.stats.total(),
                "non_finite": r.stats.non_finite,
            })),
        }
        if let Some(w) = non_finite_warning(r) {
            match self.mode {
                Mode::Bar => self.bar.println(format!("warning: {w}")),
                _ => crate::cli::warn(format_args!("warning: {w}")),
            }
        }
    }

    /// The sequence ended; `line` is the summary for people.
    pub fn finish(&self, line: &str, totals: serde_json::Value) {
        self.bar.finish_and_clear();
        match self.mode {
            Mode::Json => {
                let mut v = json!({"event": "done"});
                if let (Some(o), serde_json::Value::Object(t)) = (v.as_object_mut(), totals) {
                    o.extend(t);
                }
                self.json(v);
            }
            Mode::Quiet => {}
            Mode::Bar | Mode::Log => crate::cli::say(format_args!("{line}\n")),
        }
    }

    /// A message for people (stdout), or a JSON `info` event.
    pub fn info(&self, line: &str) {
        match self.mode {
            Mode::Json => self.json(json!({"event": "info", "message": line})),
            Mode::Quiet => {}
            Mode::Bar | Mode::Log => crate::cli::say(format_args!("{line}\n")),
        }
    }

    /// A resume found `done` of the `of` frames already in `dir`.
    pub fn resume(&self, done: u64, of: u64, dir: &std::path::Path) {
        match self.mode {
            Mode::Json => self.json(json!({
                "event": "resume", "done": done, "of": of, "out": dir.display().to_string(),
            })),
            Mode::Quiet => {}
            Mode::Bar | Mode::Log => crate::cli::say(format_args!(
                "resume: {done} of {of} frame(s) already rendered in {}\n",
                dir.display()
            )),
        }
    }

    /// A preview (`gif` or `mp4`) was written.
    pub fn preview(&self, kind: &str, path: &std::path::Path) {
        match self.mode {
            Mode::Json => self.json(json!({
                "event": "preview", "kind": kind, "file": path.display().to_string(),
            })),
            Mode::Quiet => {}
            Mode::Bar | Mode::Log => crate::cli::say(format_args!("{kind}: {}\n", path.display())),
        }
    }

    /// The render failed (JSON only: people get the error on stderr from `main`).
    pub fn error(&self, message: &str) {
        self.bar.finish_and_clear();
        if self.mode == Mode::Json {
            self.json(json!({"event": "error", "message": message}));
        }
    }
}

fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

/// `h:mm:ss`.
pub fn clock(secs: f64) -> String {
    let s = secs.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// Why frame `r` may be darker or noisier than its scene asks, if it is: samples whose
/// radiance was not finite (an overflow to infinity, or NaN) are left out of their
/// pixels (a pixel keeps the mean of the rest, and is black if none is left), and this
/// says how many.
pub fn non_finite_warning(r: &FrameReport) -> Option<String> {
    let n = r.stats.non_finite;
    (n > 0).then(|| {
        format!(
            "frame {}: {n} of {} camera samples had a radiance that is not finite (an overflow or NaN) and were left out, which darkens their pixels: look for huge material, texture or light values",
            r.frame, r.stats.camera
        )
    })
}
