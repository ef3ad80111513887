//! Command line: clap types, parsing of frame ranges, overrides merged into the scene's
//! settings, and the commands. Errors are returned to `main`, which prints them once.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use crate::pipeline::{Hooks, Overrides, render_sequence};
use crate::scene::{self, Scene};

/// Ray traces motion-blurred animation sequences from RON scenes.
///
/// With no arguments, renders the built-in showcase into out/showcase/.
#[derive(Debug, Parser)]
#[command(name = "kinescope", version, about)]
pub struct Cli {
    /// What to do (default: render the showcase).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render frames of a scene to PNG files.
    Render(RenderArgs),
    /// Render, then re-render whenever the scene or a file it references changes.
    Watch(WatchArgs),
    /// Measure each system's throughput on generated scenes and print a table.
    Bench {
        /// Small sizes (a smoke run for CI).
        #[arg(long)]
        quick: bool,
        /// Also write the results as JSON (with commit, CPU and thread count).
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
        /// Worker threads for frame renders [default: all cores].
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Validate a scene and print a summary.
    Check {
        /// The scene file.
        scene: PathBuf,
    },
}

/// Options of `kinescope render`.
#[derive(Debug, Args, Default)]
pub struct RenderArgs {
    /// The scene file (.ron).
    pub scene: PathBuf,
    /// Settings that override the file.
    #[command(flatten)]
    pub overrides: Overrides,
}

/// Options of `kinescope watch`.
#[derive(Debug, Args, Default)]
pub struct WatchArgs {
    /// The scene file (.ron).
    pub scene: PathBuf,
    /// Settings that override the file.
    #[command(flatten)]
    pub overrides: Overrides,
    /// Poll files (mtime + size) instead of relying on file-system events.
    #[arg(long)]
    pub poll: bool,
    /// Stop after N completed renders (the first one included).
    #[arg(long, value_name = "N")]
    pub exit_after: Option<u32>,
}

/// Runs the command line `args` (including the program name).
pub fn run<I, T>(args: I) -> Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = Cli::parse_from(args);
    match cli.command {
        None => {
            let path = Path::new("scenes/showcase.ron");
            let scene =
                scene::load_str(scene::SHOWCASE, path).context("the embedded showcase scene")?;
            render(scene, &Overrides::default(), PathBuf::from("out/showcase"))
        }
        Some(Command::Render(args)) => {
            let scene = scene::load_file(&args.scene)?;
            let out = default_out(&args.scene);
            render(scene, &args.overrides, out)
        }
        Some(Command::Watch(args)) => {
            let stop = std::sync::Arc::new(AtomicBool::new(false));
            let s = stop.clone();
            // Ctrl-C: finish cleanly (the running tile batch stops, no temp file is left).
            let _ = ctrlc::set_handler(move || s.store(true, std::sync::atomic::Ordering::Relaxed));
            let opts = crate::watch::WatchOptions {
                out_dir: args
                    .overrides
                    .out
                    .clone()
                    .unwrap_or_else(|| default_out(&args.scene)),
                scene: args.scene,
                overrides: args.overrides,
                poll: args.poll,
                exit_after: args.exit_after,
            };
            println!("watching {} (Ctrl-C to stop)", opts.scene.display());
            crate::watch::run(&opts, &stop, &mut |e| {
                use std::io::Write;
                match e {
                    crate::watch::WatchEvent::Failed { .. } => eprintln!("{}", e.line()),
                    _ => println!("{}", e.line()),
                }
                let _ = std::io::stdout().flush();
            })?;
            Ok(())
        }
        Some(Command::Bench {
            quick,
            json,
            threads,
        }) => {
            let report = crate::bench::run(&crate::bench::BenchOptions {
                quick,
                json,
                threads,
            })?;
            print!("{}", crate::bench::table(&report));
            Ok(())
        }
        Some(Command::Check { scene }) => {
            let s = scene::load_file(&scene)?;
            println!("{}", check_summary(&s));
            Ok(())
        }
    }
}

/// `out/<scene file stem>`.
pub fn default_out(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into());
    Path::new("out").join(stem)
}

/// The text `kinescope check` prints.
pub fn check_summary(s: &Scene) -> String {
    let m = &s.summary;
    let f = &s.settings.frames;
    format!(
        "{}: ok\n  entities:  {} ({} moving)\n  triangles: {}\n  lights:    {}\n  materials: {}\n  frames:    {}..{} ({} at {} fps), {}x{} at {} spp",
        s.path.display(),
        m.entities,
        m.moving,
        m.triangles,
        m.lights,
        m.materials,
        f.start,
        f.end,
        f.end - f.start,
        s.settings.fps,
        s.settings.width,
        s.settings.height,
        s.settings.spp
    )
}

fn render(mut scene: Scene, o: &Overrides, default_out: PathBuf) -> Result<()> {
    o.apply(&mut scene)?;
    let out = o.out.clone().unwrap_or(default_out);
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = o.threads {
        pool = pool.num_threads(n);
    }
    let pool = pool.build().context("creating the thread pool")?;
    let tty = std::io::stderr().is_terminal();
    let tiles = crate::render::tile_count(scene.settings.width, scene.settings.height);
    let bar = if tty {
        ProgressBar::new(tiles)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:40}] {pos}/{len} tiles {elapsed_precise} eta {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let cancel = AtomicBool::new(false);
    let tile_done = || bar.inc(1);
    let mut frame_start = |f: u32| {
        bar.reset();
        bar.set_prefix(format!("frame {f}"));
    };
    let mut frame_done = |r: &crate::pipeline::FrameReport| {
        if tty {
            bar.println(r.summary());
        } else {
            println!("{}", r.summary());
        }
    };
    let reports = pool.install(|| {
        render_sequence(
            &mut scene,
            &out,
            Hooks {
                cancel: &cancel,
                tile_done: &tile_done,
                frame_start: &mut frame_start,
                frame_done: &mut frame_done,
            },
        )
    })?;
    bar.finish_and_clear();
    let rays: u64 = reports.iter().map(|r| r.stats.total()).sum();
    let secs: f64 = reports.iter().map(|r| r.render.as_secs_f64()).sum();
    println!(
        "{} frame(s) in {} on {} thread(s): {:.2} Mrays/s",
        reports.len(),
        out.display(),
        pool.current_num_threads(),
        rays as f64 / secs.max(1e-9) / 1e6
    );
    Ok(())
}
