//! Command line: the clap types (only this module names clap), parsing of frame ranges,
//! the arguments turned into one validated [`Job`], and the commands. Errors are returned
//! to `main`, which prints them once.

use std::io::IsTerminal;
use std::num::NonZeroUsize;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};

use crate::ecs::Stage;
use crate::error::Error;
use crate::film::ToneCurve;
use crate::frame::RenderSettings;
use crate::frames::{FrameList, Shard, ShardMode};
use crate::job::{Job, thread_pool};
use crate::manifest::{Manifest, ManifestFolder};
use crate::output::{Format, Naming, Outputs};
use crate::pipeline::{FrameReport, Hooks, render_sequence};
use crate::progress;
use crate::scene;

/// The version line: package version and the git commit the binary was built from.
pub const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (",
    env!("KINESCOPE_COMMIT"),
    ")"
);

/// Ray traces motion-blurred animation sequences from RON scenes.
///
/// With no arguments, renders the built-in showcase into out/showcase/.
#[derive(Debug, Parser)]
#[command(
    name = "kinescope",
    version = VERSION,
    about,
    after_help = "Limits (environment; sizes take K, M, G or T):\n  \
        KINESCOPE_MAX_FILE_BYTES  largest file a scene references [default: 1G]\n  \
        KINESCOPE_MAX_TEXELS      most texels of a decoded image [default: 64M]\n  \
        KINESCOPE_MAX_FILM_BYTES  memory for a frame's film [default: the memory available]\n\n\
        Shards of `render` (without --shard), from the scheduler:\n  \
        SLURM_ARRAY_TASK_ID with SLURM_ARRAY_TASK_COUNT (or _MIN and _MAX)\n  \
        JOB_COMPLETION_INDEX with KINESCOPE_SHARDS (or --shards)"
)]
pub struct Cli {
    /// What to do (default: render the showcase).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render frames of a scene to PNG or EXR files.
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
        /// Rewrite the table between the `<!-- bench:begin -->` and `<!-- bench:end -->`
        /// lines of this Markdown file (docs/PERFORMANCE.md).
        #[arg(long, value_name = "FILE")]
        markdown: Option<PathBuf>,
        /// Also draw the results as an SVG chart: cost per entity of each system against
        /// the entity count, each frame's time by system and its rays by kind, and the
        /// ray passes.
        #[arg(long, value_name = "FILE")]
        svg: Option<PathBuf>,
        /// Take the results from a JSON file written by `--json` instead of measuring.
        #[arg(long, value_name = "FILE", conflicts_with_all = ["quick", "threads", "json"])]
        from: Option<PathBuf>,
        /// Worker threads for frame renders and the mesh BVH build [default: all cores].
        #[arg(long)]
        threads: Option<NonZeroUsize>,
        /// Only the moving-sphere scenes, at these entity counts (comma-separated, for
        /// example `10000,1000000`).
        #[arg(long, value_name = "LIST", value_delimiter = ',', conflicts_with_all = ["quick", "from"])]
        entities: Option<Vec<NonZeroUsize>>,
        /// Instead of measuring, write the ray-pass scenes' world-space triangles, each
        /// pass's rays and Kinescope's hits into this folder, for a peer renderer to
        /// trace (benches/peers/embree/README.md gives the format).
        #[arg(long, value_name = "DIR", conflicts_with_all = ["json", "markdown", "svg", "from", "threads", "entities"])]
        dump: Option<PathBuf>,
    },
    /// Work with the manifests of an output folder.
    #[command(subcommand)]
    Manifest(ManifestCommand),
    /// Validate a scene and print a summary.
    Check {
        /// The scene file.
        scene: PathBuf,
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
        /// Check with imported glTF files playing this animation, as `render
        /// --animation NAME` would.
        #[arg(long, value_name = "NAME")]
        animation: Option<String>,
    },
}

/// `kinescope manifest` subcommands.
#[derive(Debug, Subcommand)]
pub enum ManifestCommand {
    /// Merge the shard manifests of a folder (manifest.shard-I-of-N.json) into one
    /// manifest.json, after checking they record the same scene and settings.
    Merge {
        /// The output folder, or the pattern the frames were written with
        /// (shots/sc010_####.exr).
        dir: PathBuf,
        /// Where to write the merged manifest [default: DIR/manifest.json].
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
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
    /// Render only shard I of N of the frames (I from 0). Without it, a Slurm array
    /// task's or a Kubernetes Indexed Job's variables say which shard this is.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// How frames are split between shards: `interleave` (frame i of the list to shard
    /// i mod N) or `chunk` (N contiguous pieces).
    #[arg(long, value_name = "MODE", default_value = "interleave", value_parser = parse_shard_mode)]
    pub shard_mode: ShardMode,
    /// The number of shards, for a Kubernetes Indexed Job (or set KINESCOPE_SHARDS).
    #[arg(long, value_name = "N")]
    pub shards: Option<u32>,
    /// Skip frames the output folder's manifests record as rendered from the same scene
    /// (its files included) and settings, with their files unchanged.
    #[arg(long)]
    pub resume: bool,
    /// File formats, comma-separated: png (8-bit sRGB), png16 (16-bit sRGB), exr
    /// (linear half RGBA with depth, normal, albedo, motion and id layers) [default: png,
    /// or the one --out's extension names].
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = parse_format)]
    pub format: Vec<Format>,
    /// EXR colour in 32-bit float instead of half.
    #[arg(long)]
    pub exr_float: bool,
    /// Leave the depth, normal, albedo, motion and id layers out of EXR files.
    #[arg(long)]
    pub no_aovs: bool,
    /// Then write an animated GIF of the frames at the scene's fps.
    #[arg(long, value_name = "FILE")]
    pub gif: Option<PathBuf>,
    /// Then encode an H.264 MP4 of the frames at the scene's fps (needs ffmpeg).
    #[arg(long, value_name = "FILE")]
    pub mp4: Option<PathBuf>,
    /// Print nothing but warnings and errors.
    #[arg(long, conflicts_with = "json")]
    pub quiet: bool,
    /// Print one JSON object per line on stdout (start, frame_start, progress,
    /// frame_done, done, error) instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_format(s: &str) -> std::result::Result<Format, String> {
    Format::parse(s)
}

fn parse_curve(s: &str) -> std::result::Result<ToneCurve, String> {
    ToneCurve::parse(s).ok_or_else(|| format!("`{s}`: the curves are clamp, reinhard and aces"))
}

fn parse_shard_mode(s: &str) -> std::result::Result<ShardMode, String> {
    match s {
        "interleave" => Ok(ShardMode::Interleave),
        "chunk" => Ok(ShardMode::Chunk),
        _ => Err(format!("`{s}`: the modes are interleave and chunk")),
    }
}

impl RenderArgs {
    /// The shard this process renders: `--shard`, else the scheduler's variables.
    fn shard(&self) -> Result<Option<Shard>, Error> {
        let shard = match &self.shard {
            Some(text) => {
                let shard = Shard::parse(text, self.shard_mode);
                if let (Ok(s), Some(n)) = (&shard, self.shards)
                    && s.count != n
                {
                    return Err(Error::Usage(format!(
                        "--shard {text} and --shards {n} disagree"
                    )));
                }
                shard.map(Some)
            }
            None => Shard::from_env(&|k| std::env::var(k).ok(), self.shards, self.shard_mode),
        };
        shard.map_err(|e| Error::Usage(format!("--shard: {e}")))
    }
}

/// Options of `kinescope watch`.
#[derive(Debug, Args, Default)]
pub struct WatchArgs {
    /// The scene file (.ron).
    pub scene: PathBuf,
    /// Settings that override the file.
    #[command(flatten)]
    pub overrides: Overrides,
    /// Poll files (every 100 ms, comparing contents) instead of relying on file-system
    /// events (network drives, containers).
    #[arg(long)]
    pub poll: bool,
    /// Stop after N completed renders (the first one included).
    #[arg(long, value_name = "N")]
    pub exit_after: Option<std::num::NonZeroU32>,
    /// Show every render in the browser as it refines, at http://ADDR/ (default
    /// 127.0.0.1:8787; port 0 picks a free one). Loopback only unless ADDR names another
    /// interface.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = crate::live::http::DEFAULT_ADDR)]
    pub serve: Option<String>,
}

/// Runs the command line `args` (including the program name).
pub fn run<I, T>(args: I) -> Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let args: Vec<std::ffi::OsString> = args.into_iter().map(Into::into).collect();
    let cli = match Cli::try_parse_from(&args) {
        Ok(cli) => cli,
        Err(e) => {
            // A usage error is an event too for a log parser that asked for JSON (but
            // `bench --json` names a file).
            let bench = args.get(1).is_some_and(|a| a == "bench");
            if e.use_stderr() && !bench && args.iter().any(|a| a == "--json") {
                let msg = e.render().to_string();
                let first = msg
                    .lines()
                    .next()
                    .unwrap_or("")
                    .trim_start_matches("error: ");
                say(format_args!(
                    "{}\n",
                    serde_json::json!({"event": "error", "message": first})
                ));
            }
            e.exit();
        }
    };
    match cli.command {
        None => {
            let (text, path, out) = default_scene();
            let stage = scene::load_str(text, path).context("the embedded showcase scene")?;
            let source = Source {
                name: path.display().to_string(),
                hash: crate::manifest::scene_hash(text.as_bytes(), stage.dependencies()),
            };
            render(
                stage,
                Job::new(),
                &Overrides::default(),
                out.to_path_buf(),
                source,
                &RenderOpts::default(),
            )
        }
        Some(Command::Render(args)) => {
            let json = args.json;
            let result = render_command(args);
            if let Err(e) = &result
                && json
            {
                progress::Progress::new(progress::Mode::Json, 0, 0).error(&format!("{e:#}"));
            }
            result
        }
        Some(Command::Watch(args)) => {
            let stop = std::sync::Arc::new(AtomicBool::new(false));
            let s = stop.clone();
            // Ctrl-C: finish cleanly (the running tile batch stops, no temp file is left).
            let _ = ctrlc::set_handler(move || s.store(true, std::sync::atomic::Ordering::Relaxed));
            if let Some(out) = &args.overrides.out {
                let (naming, _) =
                    Naming::parse(out).map_err(|e| Error::Usage(format!("--out {e}")))?;
                if naming != Naming::folder(out) {
                    return Err(Error::Usage(format!(
                        "--out {}: watch writes frame_NNNN.png files into a folder (patterns and single files are for render)",
                        out.display()
                    ))
                    .into());
                }
            }
            let opts = crate::watch::WatchOptions {
                out_dir: args
                    .overrides
                    .out
                    .clone()
                    .unwrap_or_else(|| default_out(&args.scene)),
                job: args.overrides.job()?,
                scene: args.scene,
                poll: args.poll,
                exit_after: args.exit_after.map(|n| n.get()),
                limits: scene::ResourceLimits::from_env()?,
                animation: args.overrides.animation.clone(),
                load_hook: None,
                live: None,
            };
            let mut opts = opts;
            let _server = match &args.serve {
                Some(addr) => {
                    let live = crate::live::Live::new(&opts.scene, &opts.out_dir);
                    let server = crate::live::http::Server::start(addr, live.clone())?;
                    opts.live = Some(live);
                    say(format_args!("live view at {}\n", server.url()));
                    if !server.addr().ip().is_loopback() {
                        eprintln!(
                            "warning: serving on {}: anyone who can reach this machine can see the renders",
                            server.addr()
                        );
                    }
                    Some(server)
                }
                None => None,
            };
            say(format_args!(
                "watching {} (Ctrl-C to stop)\n",
                opts.scene.display()
            ));
            crate::watch::run(&opts, &stop, &mut |e| {
                use std::io::Write;
                match e {
                    crate::watch::WatchEvent::Failed { .. }
                    | crate::watch::WatchEvent::Waiting { .. } => eprintln!("{}", e.line()),
                    _ => say(format_args!("{}\n", e.line())),
                }
                let _ = std::io::stdout().flush();
            })?;
            Ok(())
        }
        Some(Command::Bench {
            quick,
            json,
            markdown,
            svg,
            from,
            threads,
            entities,
            dump,
        }) => {
            if let Some(dir) = dump {
                for (folder, tris, rays) in crate::bench::dump(&dir, quick)? {
                    say(format_args!(
                        "wrote {}: {tris} triangles, {rays} rays\n",
                        folder.display()
                    ));
                }
                return Ok(());
            }
            let report = match from {
                Some(path) => crate::bench::read_json(&path)?,
                None => crate::bench::run(&crate::bench::BenchOptions {
                    quick,
                    json,
                    threads,
                    entities: entities.map(|e| e.into_iter().map(|n| n.get()).collect()),
                })?,
            };
            if let Some(path) = markdown {
                crate::bench::write_markdown(&report, &path)?;
            }
            if let Some(path) = svg {
                crate::bench::write_svg(&report, &path)?;
            }
            say(format_args!("{}", crate::bench::table(&report)));
            Ok(())
        }
        Some(Command::Manifest(ManifestCommand::Merge { dir, out })) => {
            let (naming, _) =
                Naming::parse(&dir).map_err(|e| Error::Usage(format!("manifest merge {e}")))?;
            let merged = crate::manifest::merge_folder(&naming)?;
            for w in &merged.warnings {
                warn(format_args!("warning: {w}"));
            }
            let path =
                out.unwrap_or_else(|| naming.dir().join(crate::manifest::file_name(&naming, None)));
            let json = serde_json::to_vec_pretty(&merged.manifest)
                .map_err(|e| Error::Report(e.to_string()))?;
            crate::output::write_atomic(&path, &json)?;
            say(format_args!(
                "{} frame(s) in {}\n",
                merged.manifest.frames.len(),
                path.display()
            ));
            Ok(())
        }
        Some(Command::Check {
            scene,
            json,
            animation,
        }) => {
            let result = check(&scene, json, animation.as_deref());
            if let Err(e) = &result
                && json
            {
                say(format_args!(
                    "{}\n",
                    serde_json::json!({
                        "scene": scene.display().to_string(),
                        "ok": false,
                        "error": format!("{e:#}"),
                    })
                ));
            }
            result
        }
    }
}

/// `kinescope check`.
fn check(scene: &Path, json: bool, animation: Option<&str>) -> Result<()> {
    let mut stage = load_scene(scene, animation)?;
    // Fail where a render of the scene's frames would: the bounds of every entity over
    // its frames stay in the working range. Every frame, up to a budget of entity-frames
    // (then that many, evenly spaced, ends included).
    let s = stage.settings().clone();
    let samples = CHECK_BUDGET / stage.summary().entities.max(1) as u64;
    let samples = samples.clamp(2, CHECK_FRAMES) as u32;
    stage.check_frames(s.frames.clone(), s.fps, samples)?;
    crate::job::check_film_memory(s.width, s.height, Job::new().thread_count())?;
    if json {
        say(format_args!("{}\n", check_json(&stage)));
    } else {
        say(format_args!("{}\n", check_summary(&stage)));
    }
    Ok(())
}

/// Writes a line to stderr; a closed stderr is ignored (a render goes on when its log
/// collector goes away).
pub(crate) fn warn(args: std::fmt::Arguments) {
    use std::io::Write;
    let mut e = std::io::stderr().lock();
    let _ = e.write_fmt(args).and_then(|()| e.write_all(b"\n"));
}

/// Writes to stdout. A closed stdout (`kinescope render … | head -1`) ends the process
/// quietly, as it does other command-line tools, instead of panicking as `println!`
/// would; a frame being written is not left as a temp file.
pub(crate) fn say(args: std::fmt::Arguments) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    if let Err(e) = o.write_fmt(args).and_then(|()| o.flush())
        && e.kind() == std::io::ErrorKind::BrokenPipe
    {
        crate::output::remove_temps_in_flight();
        std::process::exit(0);
    }
}

/// How many entity-frames `kinescope check` runs the animation and bounds systems over
/// (well under a second's work), and at most how many frames: every frame of a scene of
/// 50 entities up to 100,000 frames.
pub const CHECK_BUDGET: u64 = 5_000_000;
/// The most frames `kinescope check` runs the systems for.
pub const CHECK_FRAMES: u64 = 100_000;

/// Loads a scene file with the resource limits of the environment, printing the
/// loader's warnings.
fn load_scene(path: &Path, animation: Option<&str>) -> Result<Stage> {
    let mut loader = scene::Loader::with_limits(scene::ResourceLimits::from_env()?)
        .playing(animation.map(str::to_string));
    let stage = loader.load_file(path);
    for w in &loader.warnings {
        warn(format_args!("warning: {w}"));
    }
    Ok(stage?)
}

/// A warning when `frames` reach outside the scene's own `scene` frames.
pub fn frames_warning(frames: &FrameList, scene: &Range<u32>) -> Option<String> {
    let b = frames.bounds();
    if b.start >= scene.start && b.end <= scene.end {
        return None;
    }
    let named = if frames.is_contiguous() {
        format!("{}..{}", b.start, b.end)
    } else {
        frames.to_string()
    };
    Some(format!(
        "frames {} reach outside the scene's own frames {}..{}: {} frame(s) will be rendered",
        crate::error::clip(&named, 120),
        scene.start,
        scene.end,
        frames.len()
    ))
}

/// What `kinescope` with no arguments renders: the embedded showcase's text, the path it
/// is shipped at (for messages and its assets), and the output folder.
pub fn default_scene() -> (&'static str, &'static Path, &'static Path) {
    (
        scene::SHOWCASE,
        Path::new("scenes/showcase.ron"),
        Path::new("out/showcase"),
    )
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
pub fn check_summary(stage: &Stage) -> String {
    let m = stage.summary();
    let s = stage.settings();
    let f = &s.frames;
    format!(
        "{}: ok\n  entities:  {} ({} moving)\n  triangles: {}\n  lights:    {}\n  materials: {}\n  frames:    {}..{} ({} at {} fps), {}x{} at {} spp",
        stage.path().display(),
        m.entities,
        m.moving,
        m.triangles,
        m.lights,
        m.materials,
        f.start,
        f.end,
        f.end - f.start,
        s.fps,
        s.width,
        s.height,
        s.spp
    )
}

/// `kinescope render`.
fn render_command(args: RenderArgs) -> Result<()> {
    let shard = args.shard()?;
    let stage = load_scene(&args.scene, args.overrides.animation.as_deref())?;
    let out = default_out(&args.scene);
    let mut job = args.overrides.job()?;
    job.shard = shard;
    // The bytes the load read may since have changed: a resume then re-renders.
    let text = crate::scene::load::read_bounded(&args.scene, u64::MAX).unwrap_or_default();
    let source = Source {
        name: args.scene.display().to_string(),
        hash: crate::manifest::scene_hash(&text, stage.dependencies()),
    };
    render(
        stage,
        job,
        &args.overrides,
        out,
        source,
        &RenderOpts::of(&args),
    )
}

/// The summary `kinescope check --json` prints.
pub fn check_json(stage: &Stage) -> serde_json::Value {
    let m = stage.summary();
    let s = stage.settings();
    serde_json::json!({
        "scene": stage.path().display().to_string(),
        "ok": true,
        "entities": m.entities,
        "moving": m.moving,
        "triangles": m.triangles,
        "lights": m.lights,
        "materials": m.materials,
        "frames": {"start": s.frames.start, "end": s.frames.end, "count": s.frames.end - s.frames.start},
        "fps": s.fps,
        "width": s.width,
        "height": s.height,
        "spp": s.spp,
        "alpha": s.alpha,
        "exposure": s.view.exposure,
        "view": s.view.curve.name(),
    })
}

/// The scene a render comes from, for its manifest.
struct Source {
    name: String,
    hash: String,
}

/// What `render` writes and prints, besides the job.
#[derive(Debug, Default)]
struct RenderOpts {
    resume: bool,
    formats: Vec<Format>,
    exr_float: bool,
    no_aovs: bool,
    gif: Option<PathBuf>,
    mp4: Option<PathBuf>,
    quiet: bool,
    json: bool,
}

impl RenderOpts {
    fn of(args: &RenderArgs) -> RenderOpts {
        RenderOpts {
            resume: args.resume,
            formats: args.format.clone(),
            exr_float: args.exr_float,
            no_aovs: args.no_aovs,
            gif: args.gif.clone(),
            mp4: args.mp4.clone(),
            quiet: args.quiet,
            json: args.json,
        }
    }
}

/// The files `--out` and `--format` ask for.
pub fn outputs(
    out: &Path,
    formats: &[Format],
    exr_float: bool,
    aovs: bool,
) -> Result<Outputs, Error> {
    let (naming, named) = Naming::parse(out).map_err(|e| Error::Usage(format!("--out {e}")))?;
    let mut formats = formats.to_vec();
    formats.sort();
    formats.dedup();
    if formats.is_empty() {
        formats.push(named.unwrap_or(Format::Png));
    }
    if let Some(n) = named
        && !formats.iter().any(|f| f.extension() == n.extension())
    {
        return Err(Error::Usage(format!(
            "--out {} names .{} files, and --format asks for {}",
            out.display(),
            n.extension(),
            formats
                .iter()
                .map(|f| f.name())
                .collect::<Vec<_>>()
                .join(",")
        )));
    }
    if formats.contains(&Format::Png) && formats.contains(&Format::Png16) {
        return Err(Error::Usage(
            "--format png and png16 would write the same .png files: choose one".into(),
        ));
    }
    Ok(Outputs {
        naming,
        formats,
        exr_float,
        aovs,
    })
}

fn render(
    stage: Stage,
    job: Job,
    o: &Overrides,
    default_out: PathBuf,
    source: Source,
    opts: &RenderOpts,
) -> Result<()> {
    let mode = if opts.json {
        progress::Mode::Json
    } else if opts.quiet {
        progress::Mode::Quiet
    } else if std::io::stderr().is_terminal() {
        progress::Mode::Bar
    } else {
        progress::Mode::Log
    };
    render_with(stage, job, o, default_out, source, opts, mode)
}

fn render_with(
    mut stage: Stage,
    mut job: Job,
    o: &Overrides,
    default_out: PathBuf,
    source: Source,
    opts: &RenderOpts,
    mode: progress::Mode,
) -> Result<()> {
    // The default is a folder, whatever the scene file's name (`poster.png.ron`).
    let given = o.out.is_some();
    let out = o.out.clone().unwrap_or(default_out);
    let mut outputs = outputs(&out, &opts.formats, opts.exr_float, !opts.no_aovs)?;
    if !given {
        outputs.naming = Naming::folder(&out);
    }
    outputs.aovs &= outputs.formats.contains(&Format::Exr);
    outputs.exr_float &= outputs.formats.contains(&Format::Exr);
    job.aovs = outputs.aovs;
    let settings = job.settings(&stage)?;
    let all = job
        .frames
        .clone()
        .unwrap_or_else(|| FrameList::range(settings.frames.clone()));
    outputs
        .naming
        .single_file(&out, all.len())
        .map_err(|e| Error::Usage(format!("--out {e}")))?;
    if outputs.naming.is_single() && job.shard.is_some_and(|s| s.count > 1) {
        return Err(Error::Usage(format!(
            "--out {}: one file is one frame, which needs no shards: render it without them",
            out.display()
        ))
        .into());
    }
    if (opts.gif.is_some() || opts.mp4.is_some()) && job.shard.is_some() {
        return Err(Error::Usage(
            "--gif and --mp4 need the whole sequence: make them in a run without shards (with --resume it renders only what the shards left)".into(),
        )
        .into());
    }
    if opts.mp4.is_some() {
        crate::preview::check_ffmpeg()?;
    }
    if let Some(w) = frames_warning(&all, &stage.settings().frames) {
        warn(format_args!("warning: {w}"));
    }
    let dir = outputs.naming.dir().to_path_buf();
    if dir.exists() && !dir.is_dir() {
        return Err(Error::Usage(format!(
            "--out {}: {} is a file, not a folder",
            out.display(),
            dir.display()
        ))
        .into());
    }
    for (flag, path) in [("--gif", &opts.gif), ("--mp4", &opts.mp4)] {
        if let Some(p) = path {
            // (The output folder may not exist yet: the render makes it, and its
            // parents.)
            let at = lexical(p);
            if lexical(&dir).starts_with(&at) {
                return Err(Error::Usage(format!(
                    "{flag} {}: is the output folder the frames go in, or holds it (name a file beside it)",
                    p.display()
                ))
                .into());
            }
            let frame = all.iter().find(|&f| {
                outputs
                    .formats
                    .iter()
                    .any(|&fmt| lexical(&outputs.naming.path(f, fmt)) == at)
            });
            if let Some(f) = frame {
                return Err(Error::Usage(format!(
                    "{flag} {}: is where frame {f} goes (name another file)",
                    p.display()
                ))
                .into());
            }
            check_preview_path(flag, p)?;
        }
    }
    let info = crate::progress::Progress::new(mode, 0, 0);
    if let Some(shard) = job.shard {
        let mine = job.frame_list(&settings);
        info.info(&format!(
            "shard {}/{}: {}",
            shard.index,
            shard.count,
            mine.map_or(
                "no frames (more shards than frames)".to_string(),
                |f| format!("{} of the {} frame(s): {f}", f.len(), all.len())
            )
        ));
    }
    let shard = job.shard;
    let mut manifest = Manifest::new(&source.name, source.hash, &settings, &outputs, shard);
    let (earlier, ignored) = Manifest::read_all(&outputs.naming);
    for w in &ignored {
        warn(format_args!("warning: {w}"));
    }
    // This run's manifest keeps what its predecessor (the same scene, settings and
    // shard) recorded: frames rendered again replace their entries as they are written.
    if let Some(prev) = earlier.iter().find(|m| {
        m.scene_hash == manifest.scene_hash
            && m.settings_hash == manifest.settings_hash
            && m.shard == manifest.shard
    }) {
        manifest.frames = prev.frames.clone();
    }
    let mut skip_render = false;
    if opts.resume
        && let Some(mine) = job.frame_list(&settings)
    {
        if mine.len() > crate::frames::MAX_LISTED {
            return Err(Error::Usage(format!(
                "--resume takes at most {} frames ({} asked for)",
                crate::frames::MAX_LISTED,
                mine.len()
            ))
            .into());
        }
        let todo: Vec<u32> = mine
            .iter()
            .filter(|&f| !manifest.is_done(&dir, &earlier, f, &outputs.file_names(f)))
            .collect();
        manifest
            .frames
            .retain(|f, _| todo.binary_search(f).is_err());
        info.resume(mine.len() - todo.len() as u64, mine.len(), &dir);
        skip_render = todo.is_empty();
        job.frames = Some(FrameList::Listed(todo));
        job.shard = None;
    }
    render_frames(
        &mut stage,
        &job,
        &settings,
        outputs.clone(),
        manifest,
        shard,
        mode,
        skip_render,
    )?;
    if let Some(path) = &opts.gif {
        crate::preview::write_gif(path, &outputs, &all, settings.fps, &settings.view)
            .with_context(|| format!("--gif {}", path.display()))?;
        info.preview("gif", path);
    }
    if let Some(path) = &opts.mp4 {
        crate::preview::write_mp4(path, &outputs, &all, settings.fps, &settings.view)
            .with_context(|| format!("--mp4 {}", path.display()))?;
        info.preview("mp4", path);
    }
    Ok(())
}

/// `p` absolute, with `.` and `..` resolved by its names alone (no symbolic links are
/// followed), for comparing paths spelled differently.
fn lexical(p: &Path) -> PathBuf {
    use std::path::Component;
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    out
}

/// Refuses, before any frame is rendered, a preview path that cannot be written: a
/// folder, or one under a file.
fn check_preview_path(flag: &str, path: &Path) -> Result<(), Error> {
    if path.is_dir() {
        return Err(Error::Usage(format!(
            "{flag} {}: is a folder (name the file to write)",
            path.display()
        )));
    }
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| {
        Error::Usage(format!(
            "{flag} {}: cannot make its folder {}: {e}",
            path.display(),
            parent.display()
        ))
    })
}

/// Renders the frames of `job` into `outputs` (none when `skip`: a resume found them
/// all done), showing progress in `mode`.
#[allow(clippy::too_many_arguments)]
fn render_frames(
    stage: &mut Stage,
    job: &Job,
    settings: &RenderSettings,
    outputs: Outputs,
    manifest: Manifest,
    shard: Option<Shard>,
    mode: progress::Mode,
    skip: bool,
) -> Result<()> {
    let count = if skip {
        0
    } else {
        job.frame_list(settings).map_or(0, |f| f.len())
    };
    let tiles = crate::render::tile_count(settings.width, settings.height);
    let progress = crate::progress::Progress::new(mode, count, tiles);
    if let Some(w) = progress.setting_warning() {
        warn(format_args!("warning: {w}"));
    }
    progress.begin(serde_json::json!({
        "width": settings.width,
        "height": settings.height,
        "spp": settings.spp,
        "out": outputs.naming.display(),
        "formats": outputs.formats.iter().map(|f| f.name()).collect::<Vec<_>>(),
    }));
    let finish = |reports: &[FrameReport]| {
        let rays: u64 = reports.iter().map(|r| r.stats.total()).sum();
        let secs: f64 = reports.iter().map(|r| r.render.as_secs_f64()).sum();
        let line = format!(
            "{} frame(s) in {} on {} thread(s): {:.2} Mrays/s",
            reports.len(),
            outputs.naming.display(),
            job.thread_count(),
            rays as f64 / secs.max(1e-9) / 1e6
        );
        progress.finish(
            &line,
            serde_json::json!({
                "frames": reports.len(),
                "render_s": (secs * 1000.0).round() / 1000.0 + 0.0,
                "rays": rays,
                "threads": job.thread_count(),
            }),
        );
    };
    if skip {
        finish(&[]);
        return Ok(());
    }
    // Ctrl-C stops the frame being rendered between tiles (a frame being written is
    // finished or removed: no temp file is left); a second Ctrl-C exits at once, removing
    // any temp file being written.
    static CANCEL: AtomicBool = AtomicBool::new(false);
    let _ = ctrlc::set_handler(|| {
        if CANCEL.swap(true, std::sync::atomic::Ordering::Relaxed) {
            crate::output::remove_temps_in_flight();
            std::process::exit(130);
        }
    });
    let tile_done = || progress.tile();
    let mut index = 0u64;
    let names = outputs.clone();
    let hooks = Hooks {
        cancel: &CANCEL,
        tile_done: &tile_done,
        frame_start: Box::new(|f: u32| {
            index += 1;
            progress.frame_start(f, index);
        }),
        pass_start: Box::new(|_, _, _| {}),
        frame_done: Box::new(|r: &FrameReport| {
            let files: Vec<String> = names
                .file_names(r.frame)
                .iter()
                .map(|n| names.naming.dir().join(n).display().to_string())
                .collect();
            progress.frame_done(r, &files);
        }),
    };
    let mut sink = ManifestFolder::new(outputs.clone(), manifest, shard);
    let reports = render_sequence(stage, job, &mut sink, hooks)?;
    finish(&reports);
    Ok(())
}

/// Settings that override the scene file.
#[derive(Debug, Args, Default, Clone)]
pub struct Overrides {
    /// Output folder (default: out/ and the scene file name without .ron); for `render`
    /// also a file pattern with # for the frame digits (shots/sc010_####.exr) or one
    /// .png or .exr file for a one-frame render (still.png).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A transparent film: camera rays that miss add no colour, and images get an alpha
    /// channel of coverage.
    #[arg(long)]
    pub alpha: bool,
    /// Exposure of display images (PNG, GIF, MP4) in stops; EXR stays linear.
    #[arg(long, value_name = "STOPS", allow_hyphen_values = true)]
    pub exposure: Option<f32>,
    /// Tone curve of display images: clamp, reinhard or aces.
    #[arg(long, value_name = "CURVE", value_parser = parse_curve)]
    pub view: Option<ToneCurve>,
    /// Frames to render: N, A-B or A..=B (B included), A..B (half-open), any range
    /// with a step (A..B:S), or a comma-separated list of these (1,3,5-9).
    #[arg(long, value_parser = parse_frames, conflicts_with = "frame")]
    pub frames: Option<FrameList>,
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
    pub threads: Option<NonZeroUsize>,
    /// Sampler seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// The animation imported glTF files play, by name (default: the scene's choice,
    /// else each file's first).
    #[arg(long, value_name = "NAME")]
    pub animation: Option<String>,
}

impl Overrides {
    /// The job these arguments ask for (its thread pool built). Settings are validated
    /// against each scene by [`Job::settings`].
    pub fn job(&self) -> Result<Job, Error> {
        // Checked here, not against a scene: `watch` must not wait for an edit that
        // cannot fix the command line.
        use crate::scene::format::{
            MAX_EXPOSURE, MAX_IMAGE_SIDE, MAX_SAMPLES, MIN_EXPOSURE, MIN_IMAGE_SIDE, MIN_SAMPLES,
        };
        if let Some(e) = self.exposure
            && !(MIN_EXPOSURE..=MAX_EXPOSURE).contains(&e)
        {
            return Err(Error::Usage(format!(
                "--exposure: must be a number of stops in {MIN_EXPOSURE}..={MAX_EXPOSURE}, got {e}"
            )));
        }
        for (flag, v, lo, hi) in [
            ("--width", self.width, MIN_IMAGE_SIDE, MAX_IMAGE_SIDE),
            ("--height", self.height, MIN_IMAGE_SIDE, MAX_IMAGE_SIDE),
            ("--spp", self.spp, MIN_SAMPLES, MAX_SAMPLES),
        ] {
            if let Some(v) = v
                && !(lo..=hi).contains(&v)
            {
                return Err(Error::Usage(format!(
                    "{flag}: must be in {lo}..={hi}, got {v}"
                )));
            }
        }
        let mut job = Job {
            frames: self.frames.clone(),
            shard: None,
            width: self.width,
            height: self.height,
            spp: self.spp,
            seed: self.seed,
            pool: None,
            progressive: false,
            alpha: self.alpha.then_some(true),
            exposure: self.exposure,
            curve: self.view,
            aovs: false,
        };
        if let Some(f) = self.frame {
            job = job.frame(f)?;
        }
        if let Some(n) = self.threads {
            job.pool = Some(Arc::new(thread_pool(Some(n))?));
        }
        Ok(job)
    }
}

/// Parses a frame list ([`FrameList::parse`]).
pub fn parse_frames(s: &str) -> std::result::Result<FrameList, String> {
    FrameList::parse(s)
}
