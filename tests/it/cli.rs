//! The real binary, run in a temporary folder.

use std::path::Path;
use std::process::{Command, Output};

const SCENE: &str = r#"Scene(
    version: 1,
    render: (width: 24, height: 16, samples: 2, frames: (start: 0, end: 3)),
    camera: (position: (0, 1, 4), look_at: (0, 0, 0)),
    materials: [(name: "red", diffuse: Rgb(0.8, 0.1, 0.1))],
    lights: [Point(position: (2, 4, 3), intensity: 20)],
    entities: [
        (name: "floor", shape: Plane()),
        (name: "ball", shape: Sphere(radius: 0.5), material: "red", transform: (translate: (0, 0.5, 0))),
    ],
)
"#;

fn kinescope(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_kinescope"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run kinescope")
}

fn pngs(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => vec![],
    };
    v.sort();
    v
}

#[test]
fn render_writes_numbered_frames_to_the_default_folder() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("ball.ron"), SCENE).unwrap();
    let out = kinescope(tmp.path(), &["render", "ball.ron"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dir = tmp.path().join("out/ball");
    assert_eq!(
        pngs(&dir),
        [
            "frame_0000.png",
            "frame_0001.png",
            "frame_0002.png",
            "manifest.json"
        ]
    );
    let img = image::open(dir.join("frame_0001.png")).unwrap();
    assert_eq!((img.width(), img.height()), (24, 16));
    // One summary line per frame when stdout is not a terminal.
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        stdout.lines().filter(|l| l.starts_with("frame ")).count(),
        3,
        "{stdout}"
    );
    assert!(stdout.contains("Mrays/s"));
}

#[test]
fn overrides_win_and_frame_ranges_follow_rust_syntax() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    let out = kinescope(
        tmp.path(),
        &[
            "render",
            "s.ron",
            "--out",
            "a",
            "--frames",
            "5..7",
            "--width",
            "10",
            "--height",
            "6",
            "--spp",
            "1",
            "--threads",
            "1",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        pngs(&tmp.path().join("a")),
        ["frame_0005.png", "frame_0006.png", "manifest.json"]
    );
    let img = image::open(tmp.path().join("a/frame_0005.png")).unwrap();
    assert_eq!((img.width(), img.height()), (10, 6));
    let out = kinescope(
        tmp.path(),
        &["render", "s.ron", "--out", "b", "--frames", "1..=2"],
    );
    assert!(out.status.success());
    assert_eq!(
        pngs(&tmp.path().join("b")),
        ["frame_0001.png", "frame_0002.png", "manifest.json"]
    );
    let out = kinescope(
        tmp.path(),
        &["render", "s.ron", "--out", "c", "--frame", "9"],
    );
    assert!(out.status.success());
    assert_eq!(
        pngs(&tmp.path().join("c")),
        ["frame_0009.png", "manifest.json"]
    );
}

#[test]
fn thread_count_does_not_change_the_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    for (dir, threads) in [("t1", "1"), ("t2", "2")] {
        let out = kinescope(
            tmp.path(),
            &[
                "render",
                "s.ron",
                "--out",
                dir,
                "--frame",
                "0",
                "--threads",
                threads,
            ],
        );
        assert!(out.status.success());
    }
    let a = std::fs::read(tmp.path().join("t1/frame_0000.png")).unwrap();
    let b = std::fs::read(tmp.path().join("t2/frame_0000.png")).unwrap();
    assert_eq!(a, b);
}

#[test]
fn bad_input_exits_non_zero_with_the_location_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = SCENE.replace("radius: 0.5", "radius: 0.5,,");
    std::fs::write(tmp.path().join("bad.ron"), &bad).unwrap();
    let out = kinescope(tmp.path(), &["render", "bad.ron"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    // The error points at the second comma.
    let (line, text) = bad
        .lines()
        .enumerate()
        .find(|(_, l)| l.contains(",,"))
        .unwrap();
    let col = text.find(",,").unwrap() + 2;
    assert!(
        err.starts_with(&format!("error: bad.ron:{}:{col}: ", line + 1)),
        "{err}"
    );
    assert!(
        !tmp.path().join("out").exists(),
        "no output for a bad scene"
    );

    std::fs::write(
        tmp.path().join("neg.ron"),
        SCENE.replace("radius: 0.5", "radius: -0.5"),
    )
    .unwrap();
    let out = kinescope(tmp.path(), &["check", "neg.ron"]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        String::from_utf8_lossy(&out.stderr).trim_end(),
        r#"error: neg.ron: entity "ball": shape.radius: must be positive, got -0.5"#
    );

    let out = kinescope(tmp.path(), &["render", "missing.ron"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).starts_with("error: missing.ron: "));

    let out = kinescope(tmp.path(), &["render", "neg.ron", "--frames", "3..3"]);
    assert_ne!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stderr).contains("empty"));

    std::fs::write(tmp.path().join("ok.ron"), SCENE).unwrap();
    let out = kinescope(tmp.path(), &["render", "ok.ron", "--width", "0"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("width: must be in 1..=16384, got 0"));
    assert!(!tmp.path().join("out").exists());
}

#[test]
fn check_prints_a_summary() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    let out = kinescope(tmp.path(), &["check", "s.ron"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with("s.ron: ok\n"), "{text}");
    assert!(text.contains("entities:  2 (0 moving)"), "{text}");
    assert!(text.contains("lights:    1"), "{text}");
    assert!(
        text.contains("frames:    0..3 (3 at 24 fps), 24x16 at 2 spp"),
        "{text}"
    );
}

#[test]
fn a_failed_write_leaves_the_previous_frame_untouched() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    let args = [
        "render", "s.ron", "--frame", "0", "--out", "o", "--width", "64", "--height", "48",
    ];
    let first = kinescope(tmp.path(), &args);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let frame = tmp.path().join("o/frame_0000.png");
    let before = std::fs::read(&frame).unwrap();
    assert!(
        before.len() > 1024,
        "the frame must outgrow the limit below"
    );
    // The same frame with another seed, where no file may grow past 1 KiB (as on a full
    // disk or over a quota): the temp file is created, then writing it fails part way.
    let out = Command::new("bash")
        .args(["-c", "trap '' XFSZ; ulimit -f 1; exec \"$0\" \"$@\""])
        .arg(env!("CARGO_BIN_EXE_kinescope"))
        .args(args)
        .args(["--seed", "7"])
        .current_dir(tmp.path())
        .output()
        .expect("run kinescope under a file-size limit");
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.starts_with("error: o/.frame_0000.png.")
            && stderr.contains(".kinescope.tmp: File too large"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(&frame).unwrap(),
        before,
        "previous frame changed"
    );
    assert_eq!(
        pngs(&tmp.path().join("o")),
        ["frame_0000.png", "manifest.json"],
        "temp file left behind"
    );
}

#[test]
fn watch_renders_then_rerenders_on_save_and_exits_after_n() {
    use std::io::BufRead;
    use std::sync::mpsc;
    use std::time::{Duration, Instant};
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("w.ron"), SCENE).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_kinescope"))
        .args(["watch", "w.ron", "--frame", "0", "--exit-after", "2"])
        .current_dir(tmp.path())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The watcher's lines as they are printed; `None` once it closes its output (exits).
    let (tx, rx) = mpsc::channel();
    let stdout = std::io::BufReader::new(child.stdout.take().unwrap());
    std::thread::spawn(move || {
        for line in stdout.lines() {
            let _ = tx.send(line.ok());
        }
        let _ = tx.send(None);
    });
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut out = String::new();
    let mut until = |done: &dyn Fn(&Option<String>) -> bool, what: &str| loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(line) => {
                if let Some(l) = &line {
                    out += l;
                    out.push('\n');
                }
                if done(&line) {
                    return out.clone();
                }
            }
            Err(_) => {
                let _ = child.kill();
                panic!("timed out waiting for {what}; output so far:\n{out}");
            }
        }
    };
    until(
        &|l| {
            l.as_deref()
                .is_some_and(|l| l.starts_with("[1] 1 frame(s) done"))
        },
        "the first render",
    );
    let frame = tmp.path().join("out/w/frame_0000.png");
    let first = std::fs::read(&frame).unwrap();
    std::fs::write(
        tmp.path().join("w.ron"),
        SCENE.replace("0.8, 0.1, 0.1", "0.1, 0.1, 0.8"),
    )
    .unwrap();
    let out = until(&|l| l.is_none(), "the watcher to exit after 2 renders");
    assert!(child.wait().unwrap().success());
    assert_ne!(std::fs::read(&frame).unwrap(), first);
    assert!(out.contains("[2] w.ron changed: rendering"), "{out}");
    assert!(out.contains("[2] preview in"), "{out}");
    assert!(out.contains("[2] 1 frame(s) done"), "{out}");
}

fn sample_report() -> kinescope::bench::BenchReport {
    use kinescope::bench::{BenchReport, BuildResult, CaseResult, PassResult};
    BenchReport {
        commit: "0123456789abcdef0123456789abcdef01234567".into(),
        cpu: "Test CPU".into(),
        threads: 2,
        quick: true,
        cases: vec![CaseResult {
            scene: "spheres 1000".into(),
            entities: 1001,
            triangles: 0,
            resolution: "160x90 1 spp".into(),
            build_ms: 1.5,
            animate_ms: 0.02,
            bounds_ms: 0.06,
            extract_ms: 0.03,
            tlas_ms: 0.4,
            tlas_build_ms: 0.8,
            tlas_refit_ms: 0.2,
            refits: 2,
            frames: 3,
            render_ms: 12.5,
            camera_rays: 14400,
            shadow_rays: 20000,
            reflection_rays: 3000,
            refraction_rays: 0,
            mrays_per_s: 2.99,
            fps: 60.0,
            peak_mib: 12.0,
        }],
        passes: vec![PassResult {
            scene: "icospheres (instanced)".into(),
            kind: "camera".into(),
            rays: 57600,
            kinescope_mrays: 3.1,
            obvhs_mrays: Some(3.2),
        }],
        builds: vec![BuildResult {
            scene: "icospheres (one mesh)".into(),
            triangles: 20482,
            builds: 5,
            best_ms: 4.31,
            worst_ms: 6.52,
            one_thread_ms: 7.77,
        }],
        probe_speedup: 1.9,
        showcase_speedup: 1.95,
    }
}

#[test]
fn bench_rewrites_the_figures_of_a_markdown_file_from_its_json() {
    let tmp = tempfile::tempdir().unwrap();
    let report = sample_report();
    kinescope::bench::write_json(&report, &tmp.path().join("r.json")).unwrap();
    assert_eq!(
        kinescope::bench::read_json(&tmp.path().join("r.json")).unwrap(),
        report
    );
    let doc = "# Figures\n\nintro: the `<!-- bench:begin -->` line starts it\n<!-- bench:begin -->\nold table\n<!-- bench:end -->\n\noutro\n";
    std::fs::write(tmp.path().join("doc.md"), doc).unwrap();
    let out = kinescope(
        tmp.path(),
        &["bench", "--from", "r.json", "--markdown", "doc.md"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = kinescope::bench::table(&report);
    assert_eq!(String::from_utf8_lossy(&out.stdout), table);
    assert!(
        table.contains("commit 0123456789ab  cpu Test CPU  threads 2  (quick)"),
        "{table}"
    );
    assert!(table.contains("spheres 1000"), "{table}");
    assert!(
        table.contains(
            "mesh BVH build                tris            ms on 2 threads   1 thread\n\
             icospheres (one mesh)        20482         4.3-6.5 (5 builds)        7.8\n"
        ),
        "{table}"
    );
    // A report from before the builds were measured still reads.
    let mut old: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("r.json")).unwrap()).unwrap();
    old.as_object_mut().unwrap().remove("builds");
    std::fs::write(tmp.path().join("old.json"), old.to_string()).unwrap();
    let read = kinescope::bench::read_json(&tmp.path().join("old.json")).unwrap();
    assert_eq!(read.builds, []);
    assert_eq!(read.passes, report.passes);
    let old_table = kinescope::bench::table(&read);
    assert!(!old_table.contains("mesh BVH build"), "{old_table}");
    assert!(old_table.contains("scaling on 2 threads"), "{old_table}");
    let expected = format!(
        "# Figures\n\nintro: the `<!-- bench:begin -->` line starts it\n<!-- bench:begin -->\n```text\n{table}```\n<!-- bench:end -->\n\noutro\n"
    );
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("doc.md")).unwrap(),
        expected
    );

    // Without the markers: an error naming the file, and the file as it was.
    std::fs::write(tmp.path().join("plain.md"), "no markers\n").unwrap();
    let out = kinescope(
        tmp.path(),
        &["bench", "--from", "r.json", "--markdown", "plain.md"],
    );
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        "error: cannot write the report: plain.md: no <!-- bench:begin --> ... <!-- bench:end --> block (each marker alone on a line)\n"
    );
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("plain.md")).unwrap(),
        "no markers\n"
    );
}

#[test]
fn bench_draws_its_json_as_an_svg_chart() {
    let tmp = tempfile::tempdir().unwrap();
    let report = sample_report();
    kinescope::bench::write_json(&report, &tmp.path().join("r.json")).unwrap();
    let out = kinescope(
        tmp.path(),
        &["bench", "--from", "r.json", "--svg", "chart.svg"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(tmp.path().join("chart.svg")).unwrap();
    assert_eq!(svg, kinescope::bench::svg(&report).unwrap());
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for label in [
        "spheres 1000",
        "icospheres (instanced) camera",
        "top-level BVH",
        "Kinescope",
        "obvhs alone",
    ] {
        assert!(svg.contains(label), "{label} is missing");
    }
}

#[test]
fn version_names_the_commit_the_binary_was_built_from() {
    let out = kinescope(Path::new("."), &["--version"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let expected = format!(
        "kinescope {} ({})\n",
        env!("CARGO_PKG_VERSION"),
        kinescope::COMMIT
    );
    assert_eq!(text, expected);
    // Built in a git checkout: a full commit hash (CI builds from a clone).
    let head = Command::new("git")
        .args(["rev-parse", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output();
    if let Some(head) = head.ok().filter(|o| o.status.success()) {
        assert_eq!(
            kinescope::COMMIT,
            String::from_utf8_lossy(&head.stdout).trim()
        );
    }
}

#[test]
fn render_takes_a_glb_file_and_its_animation_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/gltf/keys.glb");
    std::fs::copy(&src, tmp.path().join("keys.glb")).unwrap();
    let small = ["--width", "16", "--height", "9", "--spp", "1"];
    let mut args = vec!["render", "keys.glb", "--frame", "13"];
    args.extend(small);
    let out = kinescope(tmp.path(), &args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        pngs(&tmp.path().join("out/keys")),
        ["frame_0013.png", "manifest.json"]
    );
    // The file's animation is "Animation": another name is an error listing it.
    args.extend(["--animation", "Walk"]);
    let out = kinescope(tmp.path(), &args);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("keys.glb: file: has no animation named \"Walk\" (it has: \"Animation\")"),
        "{err}"
    );
    // `check` takes the same choice.
    let out = kinescope(tmp.path(), &["check", "keys.glb", "--animation", "Walk"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("keys.glb: file: has no animation named \"Walk\" (it has: \"Animation\")"),
        "{err}"
    );
    let out = kinescope(
        tmp.path(),
        &["check", "keys.glb", "--animation", "Animation"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A scene that imports no glTF file has no animation to choose.
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    for cmd in ["render", "check"] {
        let out = kinescope(tmp.path(), &[cmd, "s.ron", "--animation", "Walk"]);
        assert_eq!(out.status.code(), Some(1), "{cmd}");
        assert_eq!(
            String::from_utf8_lossy(&out.stderr),
            "error: --animation \"Walk\": s.ron imports no glTF file, so it has no animation to play\n",
            "{cmd}"
        );
    }
    // Its frames are the animation's: Blender's 1 to 49 at 24 fps.
    let out = kinescope(tmp.path(), &["check", "keys.glb"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("frames:    1..50 (49 at 24 fps)"), "{text}");
}

/// Counts that must be at least one are refused as the command line is read.
#[test]
fn zero_counts_are_refused_on_the_command_line() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    for (args, flag) in [
        (&["bench", "--entities", "0"][..], "--entities <LIST>"),
        (&["bench", "--entities", "10,0"][..], "--entities <LIST>"),
        (
            &["watch", "s.ron", "--exit-after", "0"][..],
            "--exit-after <N>",
        ),
    ] {
        let out = kinescope(tmp.path(), args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.starts_with(&format!("error: invalid value '0' for '{flag}'")),
            "{args:?}: {err}"
        );
    }
    assert!(
        pngs(&tmp.path().join("out/s")).is_empty(),
        "nothing rendered"
    );
}

/// Samples whose radiance overflows are left out of their pixels, and the render says
/// how many, naming the frame; a render without any says nothing of it.
#[test]
fn samples_that_are_not_finite_are_counted_in_a_warning() {
    let tmp = tempfile::tempdir().unwrap();
    // A light of 3e38 on a ball of diffuse colour 1000: its irradiance times the
    // colour overflows to infinity where the ball faces it (the floor's does not).
    let text = SCENE
        .replace("intensity: 20", "intensity: 3e38")
        .replace("Rgb(0.8, 0.1, 0.1)", "Rgb(1000, 1000, 1000)");
    assert_eq!(
        text.matches("3e38").count() + text.matches("1000, 1000").count(),
        2
    );
    std::fs::write(tmp.path().join("hot.ron"), &text).unwrap();
    std::fs::write(tmp.path().join("s.ron"), SCENE).unwrap();
    let out = kinescope(
        tmp.path(),
        &["render", "hot.ron", "--quiet", "--frame", "0"],
    );
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let rest = err
        .strip_prefix("warning: frame 0: ")
        .unwrap_or_else(|| panic!("{err}"));
    let (n, rest) = rest.split_once(" of ").expect("a count");
    let n: u64 = n.parse().expect("a number");
    let (m, rest) = rest.split_once(' ').expect("a total");
    let m: u64 = m.parse().expect("a number");
    assert!(n > 0 && n < m, "{n} of {m}");
    assert_eq!(
        rest,
        "camera samples had a radiance that is not finite (an overflow or NaN) and were left out, which darkens their pixels: look for huge material, texture or light values\n"
    );
    // The JSON report carries the count.
    let out = kinescope(tmp.path(), &["render", "hot.ron", "--json", "--frame", "0"]);
    let done = String::from_utf8_lossy(&out.stdout)
        .lines()
        .find(|l| l.contains("\"frame_done\""))
        .map(str::to_string)
        .expect("a frame_done event");
    let v: serde_json::Value = serde_json::from_str(&done).unwrap();
    assert_eq!(v["non_finite"], n);
    let out = kinescope(tmp.path(), &["render", "s.ron", "--quiet"]);
    assert!(out.status.success());
    assert_eq!(String::from_utf8_lossy(&out.stderr), "");
}

/// Reads little-endian 32-bit words.
fn words(bytes: &[u8]) -> Vec<[u8; 4]> {
    bytes
        .chunks_exact(4)
        .map(|w| w.try_into().expect("four bytes"))
        .collect()
}

#[test]
fn bench_dumps_triangles_rays_and_hits_that_a_peer_traces_to_the_same_answers() {
    use kinescope::math::{Vec3A, bvh_ray};
    use obvhs::BvhBuildParams;
    use obvhs::cwbvh::builder::build_cwbvh_from_tris;
    use obvhs::triangle::Triangle;
    let tmp = tempfile::tempdir().unwrap();
    let written = kinescope::bench::dump(tmp.path(), true).unwrap();
    assert_eq!(written.len(), 2);
    let (dir, n_tris, n_rays) = &written[1];
    assert_eq!(*dir, tmp.path().join("one-mesh"));
    let read = |name: &str| std::fs::read(dir.join(name)).unwrap();
    let f = |w: [u8; 4]| f32::from_le_bytes(w);
    let u = |w: [u8; 4]| u32::from_le_bytes(w);
    let tri_words = words(&read("triangles.bin"));
    assert_eq!(tri_words.len(), n_tris * 9);
    let tris: Vec<Triangle> = tri_words
        .chunks_exact(9)
        .map(|t| {
            let v = |k: usize| Vec3A::new(f(t[k]), f(t[k + 1]), f(t[k + 2]));
            Triangle {
                v0: v(0),
                v1: v(3),
                v2: v(6),
            }
        })
        .collect();
    // An independent tracer over the dumped triangles alone: obvhs's own BVH.
    let bvh = build_cwbvh_from_tris(
        &tris,
        BvhBuildParams::fast_build(),
        &mut std::time::Duration::default(),
    );
    let rays = |name: &str| -> Vec<(obvhs::ray::Ray, f32)> {
        words(&read(name))
            .chunks_exact(8)
            .map(|r| {
                let o = Vec3A::new(f(r[0]), f(r[1]), f(r[2]));
                let d = Vec3A::new(f(r[3]), f(r[4]), f(r[5]));
                (bvh_ray(o, d, f(r[6])), f(r[6]))
            })
            .collect()
    };
    let mut total = 0;
    for pass in ["camera", "bounce"] {
        let rays = rays(&format!("{pass}.rays"));
        let hits = words(&read(&format!("{pass}.hits")));
        assert_eq!(hits.len(), 2 * rays.len(), "{pass}");
        total += rays.len();
        let (mut hit, mut differ) = (0, 0);
        for ((ray, _), h) in rays.iter().zip(hits.chunks_exact(2)) {
            let (t, prim) = (f(h[0]), u(h[1]));
            let mut peer = obvhs::ray::RayHit::none();
            let found = bvh.ray_traverse(*ray, &mut peer, |r, i| {
                tris[bvh.primitive_indices[i] as usize].intersect(r)
            });
            if prim == u32::MAX {
                differ += usize::from(found);
                assert_eq!(t, f32::INFINITY);
                continue;
            }
            hit += 1;
            // The named triangle is hit at the recorded distance.
            let own = tris[prim as usize].intersect(ray);
            assert!((own - t).abs() <= 1e-4 * t.max(1.0), "{pass}: {own} vs {t}");
            differ += usize::from(!found || (peer.t - t).abs() > 1e-4 * t.max(1.0));
        }
        assert!(hit > rays.len() / 4, "{pass}: {hit} hits of {}", rays.len());
        assert!(
            differ * 1000 <= rays.len(),
            "{pass}: {differ} of {}",
            rays.len()
        );
    }
    let shadow = rays("shadow.rays");
    let occluded = words(&read("shadow.hits"));
    assert_eq!(occluded.len(), shadow.len());
    total += shadow.len();
    let (mut blocked, mut differ) = (0, 0);
    for ((ray, _), o) in shadow.iter().zip(&occluded) {
        let peer = !bvh.ray_traverse_miss(*ray, |r, i| {
            tris[bvh.primitive_indices[i] as usize].intersect(r)
        });
        let ours = u(*o) == 1;
        assert!(u(*o) <= 1);
        blocked += usize::from(ours);
        differ += usize::from(ours != peer);
    }
    assert!(
        blocked > 0 && blocked < shadow.len(),
        "{blocked} of {}",
        shadow.len()
    );
    assert!(
        differ * 1000 <= shadow.len(),
        "shadow: {differ} of {}",
        shadow.len()
    );
    assert_eq!(total, *n_rays);
}
