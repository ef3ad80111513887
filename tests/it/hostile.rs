//! Hostile and careless input, through the real binary: every case fails with a clear
//! error (and a non-zero exit) in bounded time and memory, never a panic, a hang or an
//! abort. Memory cases run under an address-space cap (`prlimit --as`), so a regression
//! that allocates shows up as a failure here, not as a slow machine.

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What a run of the binary did.
struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// Runs `kinescope args` in `dir` (under `prlimit --as=<cap>` when given), killing it
/// after `limit`: a hang fails the test instead of stalling the suite.
fn run(dir: &Path, args: &[&str], cap: Option<&str>, env: &[(&str, &str)], limit: Duration) -> Run {
    let bin = env!("CARGO_BIN_EXE_kinescope");
    let mut cmd = match cap {
        Some(cap) => {
            let mut c = Command::new("prlimit");
            let bytes = kinescope::scene::parse_size(cap).expect("a size like 1G");
            c.arg(format!("--as={bytes}")).arg(bin);
            c
        }
        None => Command::new(bin),
    };
    cmd.args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    let mut child = cmd
        .spawn()
        .expect("run kinescope (prlimit is in util-linux)");
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("kinescope {args:?} did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut stdout = String::new();
    let mut stderr = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    Run {
        code: status.code(),
        stdout,
        stderr,
    }
}

const SECS: Duration = Duration::from_secs(30);

/// Sends SIGINT (Ctrl-C) to `child` and waits for it: its exit code and stderr.
fn interrupt(mut child: std::process::Child) -> (Option<i32>, String) {
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let status = child.wait().unwrap();
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        e.read_to_string(&mut stderr).unwrap();
    }
    (status.code(), stderr)
}

/// Runs `args` in `dir` and asserts that it fails (exit 1) with exactly `message` after
/// `error: ` on stderr.
fn fails_with(dir: &Path, args: &[&str], cap: Option<&str>, env: &[(&str, &str)], message: &str) {
    let r = run(dir, args, cap, env, SECS);
    assert_eq!(r.code, Some(1), "{args:?}: {}", r.stderr);
    assert_eq!(r.stderr.trim_end(), format!("error: {message}"), "{args:?}");
}

/// A scene with `entities` (after a unit sphere named "a") and `lights`.
fn scene(entities: &str, lights: &str) -> String {
    format!(
        "Scene(version: 1, render: (width: 16, height: 12, samples: 1),\n camera: (position: (0, 1, 5), look_at: (0, 0, 0)),\n lights: [{lights}],\n entities: [(name: \"a\", shape: Sphere(radius: 1.0)), {entities}])\n"
    )
}

/// `check` and `render` of `text` both fail, with exactly `message` (after `error: `).
fn both_fail(text: &str, message: &str) {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), text).unwrap();
    for cmd in ["check", "render"] {
        let r = run(tmp.path(), &[cmd, "s.ron"], None, &[], SECS);
        assert_eq!(r.code, Some(1), "{cmd}: {}", r.stderr);
        assert_eq!(r.stderr.trim_end(), format!("error: {message}"), "{cmd}");
    }
}

#[test]
fn finite_but_huge_values_are_refused_by_check_and_render_alike() {
    both_fail(
        &scene(
            "(name: \"big\", shape: Sphere(radius: 18446744073709551615))",
            "",
        ),
        "s.ron: entity \"big\": shape.radius: 1.8446744e19 is outside the working range: lengths must be within 1e-6..=1e6",
    );
    both_fail(
        &scene(
            "(name: \"box\", shape: Box(min: (0, 0, 0), max: (1e38, 1, 1)))",
            "",
        ),
        "s.ron: entity \"box\": shape.max: [1e38, 1.0, 1.0] is outside the working range: components must be within ±1e6",
    );
    both_fail(
        &scene(
            "(name: \"k\", shape: Sphere(radius: 1.0), motion: (translate: (keys: [(time: 0, value: (0, 0, 0)), (time: 1, value: (3.4e38, 0, 0))])))",
            "",
        ),
        "s.ron: entity \"k\": motion.translate.keys[1].value: [3.4e38, 0.0, 0.0] is outside the working range: components must be within ±1e6",
    );
    both_fail(
        &scene(
            "(name: \"s\", shape: Sphere(radius: 1.0), transform: (scale: (1e29, 1, 1)))",
            "",
        ),
        "s.ron: entity \"s\": transform.scale: [1e29, 1.0, 1.0] is outside the working range: magnitudes must be within 1e-6..=1e6",
    );
    both_fail(
        &scene(
            "",
            "Rect(position: (0, -3e38, 0), normal: (0, 1, 0), size: (1, 1))",
        ),
        "s.ron: light 0: position: [0.0, -3e38, 0.0] is outside the working range: components must be within ±1e6",
    );
    both_fail(
        &scene(
            "(name: \"spin\", shape: Sphere(radius: 1.0), motion: (rotate: (keys: [(time: 0, value: (0, 0, 0)), (time: 1, value: (1e38, 0, 0))])))",
            "",
        ),
        "s.ron: entity \"spin\": motion.rotate.keys[1].value: [1e38, 0.0, 0.0] is outside the working range: angles must be within ±1e6°",
    );
    both_fail(
        &scene(
            "",
            "Point(position: (0, 5, 0), color: (1e30, 1, 1), intensity: 1e30)",
        ),
        "s.ron: light 0: intensity: 1e30 times the colour [1e30, 1.0, 1.0] overflows",
    );
}

#[test]
fn an_obj_vertex_out_of_range_names_the_entity_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(
        tmp.path().join("m.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 -3e38 0\nf 1 2 3\n",
    )
    .unwrap();
    let text = scene("(name: \"mesh\", shape: Obj(path: \"m.obj\"))", "");
    std::fs::write(tmp.path().join("s.ron"), text).unwrap();
    fails_with(
        tmp.path(),
        &["check", "s.ron"],
        None,
        &[],
        "s.ron: entity \"mesh\": shape.path: m.obj:3: coordinate `-3e38` is outside the working range ±1e6",
    );
}

#[test]
fn motion_past_the_working_range_fails_the_frame_naming_the_entity_and_check_sees_it() {
    let tmp = tempfile::tempdir().unwrap();
    let fast = "(name: \"fast\", shape: Sphere(radius: 1.0), motion: (velocity: (1e6, 0, 0)))";
    std::fs::write(tmp.path().join("s.ron"), scene(fast, "")).unwrap();
    // Frame 48,000,000 at 24 fps is 2·10⁶ s: the sphere is 2·10¹² from the origin.
    let r = run(
        tmp.path(),
        &["render", "s.ron", "--frame", "48000000"],
        None,
        &[],
        SECS,
    );
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    assert!(
        r.stderr.ends_with(
            "error: s.ron: entity \"fast\": transform: at frame 48000000 its bounds reach 2e12, outside the working range ±1e12 (move or scale it less)\n"
        ),
        "{}",
        r.stderr
    );
    // The same scene whose own frames reach that far fails `check`.
    let text = scene(fast, "").replace(
        "samples: 1)",
        "samples: 1, frames: (start: 0, end: 48000001))",
    );
    std::fs::write(tmp.path().join("long.ron"), text).unwrap();
    let r = run(tmp.path(), &["check", "long.ron"], None, &[], SECS);
    assert_eq!(r.code, Some(1), "{}", r.stdout);
    assert!(
        r.stderr.contains("entity \"fast\": transform:"),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr.contains("outside the working range ±1e12"),
        "{}",
        r.stderr
    );
}

#[test]
fn rotations_too_long_to_split_are_refused_not_allocated() {
    let tmp = tempfile::tempdir().unwrap();
    // Keys alternating 0° and 10⁶°, 0.01 s apart: 11,112 steps of 90° between two.
    let track = |n: usize| {
        let keys: Vec<String> = (0..n)
            .map(|i| {
                format!(
                    "(time: {}, value: ({}, 0, 0))",
                    i as f32 * 0.01,
                    if i % 2 == 0 { 0 } else { 1_000_000 }
                )
            })
            .collect();
        format!("motion: (rotate: (keys: [{}]))", keys.join(", "))
    };
    let expect = "the scene's rotations turn too far: split into steps of at most 90° they need more than 4194304 keys in all (use angular_velocity for a steady spin)";
    // One track of 400 keys: 4.4 million steps.
    let one = format!(
        "(name: \"wild\", shape: Sphere(radius: 1.0), {})",
        track(400)
    );
    // 200 entities of 47 keys each, 511,152 steps each: the budget is the scene's.
    let many: Vec<String> = (0..200)
        .map(|i| {
            format!(
                "(name: \"e{i}\", shape: Sphere(radius: 1.0), {})",
                track(47)
            )
        })
        .collect();
    for (name, entities, who) in [
        ("one.ron", one, "wild"),
        ("many.ron", many.join(", "), "e8"),
    ] {
        std::fs::write(tmp.path().join(name), scene(&entities, "")).unwrap();
        let r = run(tmp.path(), &["check", name], Some("1G"), &[], SECS);
        assert_eq!(r.code, Some(1), "{name}: {}", r.stderr);
        assert!(
            r.stderr
                .contains(&format!("entity \"{who}\": motion.rotate.keys["))
                && r.stderr.trim_end().ends_with(expect),
            "{name}: {}",
            r.stderr
        );
    }
    // One key of 10⁶° is fine: 11,112 steps.
    let text = scene(
        "(name: \"spin\", shape: Sphere(radius: 1.0), motion: (rotate: (keys: [(time: 0, value: (0, 0, 0)), (time: 1, value: (1e6, 0, 0))])))",
        "",
    );
    std::fs::write(tmp.path().join("ok.ron"), text).unwrap();
    let r = run(tmp.path(), &["render", "ok.ron"], Some("1G"), &[], SECS);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
}

#[test]
fn a_frame_range_of_four_billion_renders_without_reserving_it() {
    // Found in review: the loop reserved a report per frame up front (720 GB).
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), scene("", "")).unwrap();
    let bin = env!("CARGO_BIN_EXE_kinescope");
    let cap = kinescope::scene::parse_size("1G").unwrap();
    let mut child = Command::new("prlimit")
        .arg(format!("--as={cap}"))
        .args([
            bin,
            "render",
            "s.ron",
            "--frames",
            "0..4294967295",
            "--out",
            "o",
        ])
        .current_dir(tmp.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !tmp.path().join("o/frame_0002.png").exists() {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("exited early: {status}");
        }
        assert!(start.elapsed() < SECS, "no frames");
        std::thread::sleep(Duration::from_millis(5));
    }
    let (code, stderr) = interrupt(child);
    assert_eq!(code, Some(130), "{stderr}");
    assert!(
        stderr
            .starts_with("warning: frames 0..4294967295 reach outside the scene's own frames 0..1"),
        "{stderr}"
    );
}

#[test]
fn frames_are_written_with_the_permissions_of_any_new_file() {
    // Found in review: temp files are private (0600), and the rename kept that.
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), scene("", "")).unwrap();
    let r = run(
        tmp.path(),
        &["render", "s.ron", "--out", "o"],
        None,
        &[],
        SECS,
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    std::fs::File::create(tmp.path().join("o/plain")).unwrap();
    assert_eq!(
        mode(&tmp.path().join("o/frame_0000.png")),
        mode(&tmp.path().join("o/plain"))
    );
}

/// A 16384 x 16384 grey PNG (about 1 MB on disk, 268 million texels).
fn huge_png(path: &Path) {
    let side = 16384u32;
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut enc = png_encoder(file, side);
    let row = vec![128u8; side as usize];
    let mut w = enc.stream_writer().unwrap();
    for _ in 0..side {
        std::io::Write::write_all(&mut w, &row).unwrap();
    }
    w.finish().unwrap();
    enc.finish().unwrap();
}

fn png_encoder<W: std::io::Write>(w: W, side: u32) -> png::Writer<W> {
    let mut e = png::Encoder::new(w, side, side);
    e.set_color(png::ColorType::Grayscale);
    e.set_depth(png::BitDepth::Eight);
    e.set_compression(png::Compression::Fast);
    e.write_header().unwrap()
}

#[test]
fn a_huge_image_is_refused_from_its_header_under_a_memory_cap() {
    let tmp = tempfile::tempdir().unwrap();
    huge_png(&tmp.path().join("huge.png"));
    assert!(
        std::fs::metadata(tmp.path().join("huge.png"))
            .unwrap()
            .len()
            < 4 << 20
    );
    let materials = "materials: [(name: \"t\", diffuse: Image(path: \"huge.png\"), bump: Height(path: \"huge.png\"))],";
    let text = scene(
        "(name: \"b\", shape: Sphere(radius: 1.0), material: \"t\")",
        "",
    )
    .replace(" lights:", &format!(" {materials}\n lights:"));
    std::fs::write(tmp.path().join("s.ron"), &text).unwrap();
    fails_with(
        tmp.path(),
        &["check", "s.ron"],
        Some("1G"),
        &[],
        "s.ron: material \"t\": diffuse.path: huge.png: 16384x16384 is 268435456 texels; the limit is 67108864 (raise it with KINESCOPE_MAX_TEXELS=<texels>)",
    );
    // Raised past the image, the decoder's own allocation bound (the image's size)
    // still applies, and the cap shows whether decoding stays within it: the decoded
    // colour image alone would be 4 GiB.
    let r = run(
        tmp.path(),
        &["check", "s.ron"],
        Some("2G"),
        &[("KINESCOPE_MAX_TEXELS", "1G")],
        Duration::from_secs(120),
    );
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    assert_eq!(
        r.stderr.trim_end(),
        "error: s.ron: material \"t\": diffuse.path: huge.png: 16384x16384: not enough memory for its 4096 MiB of decoded texels"
    );
}

#[test]
fn devices_fifos_and_folders_are_refused_by_type_without_reading() {
    let tmp = tempfile::tempdir().unwrap();
    let fifo = tmp.path().join("pipe.obj");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    std::fs::create_dir(tmp.path().join("folder.png")).unwrap();
    let cases = [
        (
            "Obj(path: \"pipe.obj\")",
            "pipe.obj: is a FIFO (named pipe), not a regular file",
        ),
        (
            "Obj(path: \"/dev/zero\")",
            "/dev/zero: is a character device, not a regular file",
        ),
        (
            "Obj(path: \"/dev/urandom\")",
            "/dev/urandom: is a character device, not a regular file",
        ),
    ];
    for (shape, why) in cases {
        let text = scene(&format!("(name: \"m\", shape: {shape})"), "");
        std::fs::write(tmp.path().join("s.ron"), text).unwrap();
        let r = run(tmp.path(), &["check", "s.ron"], Some("1G"), &[], SECS);
        assert_eq!(r.code, Some(1));
        assert_eq!(
            r.stderr.trim_end(),
            format!("error: s.ron: entity \"m\": shape.path: {why}")
        );
    }
    for (path, why) in [
        (
            "pipe.obj",
            "pipe.obj: is a FIFO (named pipe), not a regular file",
        ),
        (
            "/dev/zero",
            "/dev/zero: is a character device, not a regular file",
        ),
        ("folder.png", "folder.png: is a folder, not a regular file"),
    ] {
        let text = scene(
            "(name: \"b\", shape: Sphere(radius: 1.0), material: \"t\")",
            "",
        )
        .replace(
            " lights:",
            &format!(" materials: [(name: \"t\", diffuse: Image(path: \"{path}\"))],\n lights:"),
        );
        std::fs::write(tmp.path().join("s.ron"), text).unwrap();
        let r = run(tmp.path(), &["check", "s.ron"], Some("1G"), &[], SECS);
        assert_eq!(r.code, Some(1));
        assert_eq!(
            r.stderr.trim_end(),
            format!("error: s.ron: material \"t\": diffuse.path: {why}")
        );
    }
    // The scene file itself, and an oversized regular file.
    fails_with(
        tmp.path(),
        &["check", "/dev/zero"],
        Some("1G"),
        &[],
        "/dev/zero: is a character device, not a regular file",
    );
    std::fs::write(tmp.path().join("big.obj"), vec![b'#'; 4096]).unwrap();
    let text = scene("(name: \"m\", shape: Obj(path: \"big.obj\"))", "");
    std::fs::write(tmp.path().join("s.ron"), text).unwrap();
    fails_with(
        tmp.path(),
        &["check", "s.ron"],
        None,
        &[("KINESCOPE_MAX_FILE_BYTES", "1K")],
        "s.ron: entity \"m\": shape.path: big.obj: is 4 KiB; the limit for a scene file or a file it references is 1 KiB (raise it with KINESCOPE_MAX_FILE_BYTES=<bytes>)",
    );
}

#[test]
fn a_film_too_big_for_memory_is_refused_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), scene("", "")).unwrap();
    let args = [
        "render", "s.ron", "--width", "16384", "--height", "16384", "--out", "o",
    ];
    let r = run(tmp.path(), &args, Some("2G"), &[], SECS);
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    let msg = r.stderr.trim_end();
    assert!(
        msg.starts_with("error: a 16384x16384 frame needs about 11.2 GiB of memory, more than the memory available (")
            && msg.ends_with("): render it smaller, free memory, or set KINESCOPE_MAX_FILM_BYTES=<bytes>"),
        "{msg}"
    );
    assert!(!tmp.path().join("o").exists(), "nothing is written");
    // `check` says the same of a scene that asks for that size itself.
    let big = scene("", "").replace("width: 16, height: 12", "width: 16384, height: 16384");
    std::fs::write(tmp.path().join("big.ron"), big).unwrap();
    let c = run(tmp.path(), &["check", "big.ron"], Some("2G"), &[], SECS);
    assert_eq!(c.code, Some(1));
    assert!(
        c.stderr.starts_with("error: a 16384x16384 frame needs about 11.2 GiB of memory, more than the memory available ("),
        "{}",
        c.stderr
    );
    fails_with(
        tmp.path(),
        &args,
        None,
        &[("KINESCOPE_MAX_FILM_BYTES", "1G")],
        "a 16384x16384 frame needs about 11.2 GiB of memory, more than the limit KINESCOPE_MAX_FILM_BYTES sets (1 GiB): render it smaller, free memory, or set KINESCOPE_MAX_FILM_BYTES=<bytes>",
    );
    fails_with(
        tmp.path(),
        &args,
        None,
        &[("KINESCOPE_MAX_FILM_BYTES", "lots")],
        "KINESCOPE_MAX_FILM_BYTES=lots: expected a number, optionally with K, M, G or T (powers of 1024)",
    );
}

#[test]
fn absurd_thread_counts_and_far_frame_ranges_are_caught() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), scene("", "")).unwrap();
    let r = run(
        tmp.path(),
        &["render", "s.ron", "--threads", "100000"],
        None,
        &[],
        SECS,
    );
    assert_eq!(r.code, Some(1));
    let cores = std::thread::available_parallelism().unwrap().get();
    assert_eq!(
        r.stderr.trim_end(),
        format!(
            "error: --threads 100000 is more than 16 per core ({cores} core(s) here: at most {})",
            16 * cores
        )
    );
    let r = run(
        tmp.path(),
        &["render", "s.ron", "--frames", "5..7", "--out", "o"],
        None,
        &[],
        SECS,
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stderr.starts_with(
            "warning: frames 5..7 reach outside the scene's own frames 0..1: 2 frame(s) will be rendered\n"
        ),
        "{}",
        r.stderr
    );
    let r = run(
        tmp.path(),
        &["render", "s.ron", "--frames", "0..1", "--out", "o"],
        None,
        &[],
        SECS,
    );
    assert!(!r.stderr.contains("warning"), "{}", r.stderr);
}

#[test]
fn text_errors_have_positions_and_short_echoes() {
    let tmp = tempfile::tempdir().unwrap();
    let w = |name: &str, bytes: &[u8]| std::fs::write(tmp.path().join(name), bytes).unwrap();
    let err = |args: &[&str]| run(tmp.path(), args, None, &[], SECS).stderr;
    // Invalid UTF-8: its line and column.
    w("bad.ron", b"Scene(version: 1,\n  render: (wid\xffth: 3))");
    assert_eq!(
        err(&["check", "bad.ron"]).trim_end(),
        "error: bad.ron:2:15: not valid UTF-8 (byte 0xFF); scene files are UTF-8 text"
    );
    // A byte-order mark is skipped, with a note; columns still count from the file's start.
    w("bom.ron", "\u{feff}Scene(version: 1)".as_bytes());
    let r = run(tmp.path(), &["check", "bom.ron"], None, &[], SECS);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert_eq!(
        r.stderr,
        "warning: bom.ron: starts with a UTF-8 byte-order mark (U+FEFF); skipped\n"
    );
    w("bom2.ron", "\u{feff}Scene(versio: 1)".as_bytes());
    assert!(
        err(&["check", "bom2.ron"])
            .starts_with("warning: bom2.ron: starts with a UTF-8 byte-order mark")
    );
    assert!(err(&["check", "bom2.ron"]).contains("error: bom2.ron:1:8: "));
    // A 1 MB name is not repeated whole.
    let name = "n".repeat(1 << 20);
    w(
        "name.ron",
        scene(
            &format!("(name: \"{name}\", shape: Sphere(radius: -1.0))"),
            "",
        )
        .as_bytes(),
    );
    let e = err(&["check", "name.ron"]);
    assert!(e.len() < 300, "{} bytes", e.len());
    assert_eq!(
        e.trim_end(),
        format!(
            "error: name.ron: entity \"{}\"… (1048576 bytes): shape.radius: must be positive, got -1",
            "n".repeat(48)
        )
    );
    // Nor a 1 MB token the parser choked on.
    w(
        "field.ron",
        format!("Scene(version: 1, {}: 3)", "x".repeat(1 << 20)).as_bytes(),
    );
    let e = err(&["check", "field.ron"]);
    assert!(e.len() < 400, "{} bytes", e.len());
    assert!(
        e.starts_with(&format!(
            "error: field.ron:1:19: Unexpected field named `{}…` in `Scene`",
            "x".repeat(48)
        )),
        "{e}"
    );
    // File contents: only the first few characters of the offending token.
    w(
        "m.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 TOPSECRET-4242\n",
    );
    w(
        "o.ron",
        scene("(name: \"m\", shape: Obj(path: \"m.obj\"))", "").as_bytes(),
    );
    let e = err(&["check", "o.ron"]);
    assert_eq!(
        e.trim_end(),
        "error: o.ron: entity \"m\": shape.path: m.obj:4: `TOPSECRE…` is not a vertex reference"
    );
    // A 10 MB OBJ line: its line number, and a short message.
    let mut obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv".to_vec();
    for _ in 0..(10 << 20) / 4 {
        obj.extend_from_slice(b" 0.5");
    }
    obj.extend_from_slice(b"\nf 1 2 3\n");
    w("long.obj", &obj);
    w(
        "l.ron",
        scene("(name: \"m\", shape: Obj(path: \"long.obj\"))", "").as_bytes(),
    );
    assert_eq!(
        err(&["check", "l.ron"]).trim_end(),
        "error: l.ron: entity \"m\": shape.path: long.obj:4: expected 3 or 4 or 6 or 7 numbers after `v`, got 2621440"
    );
    // A huge triangle is out of range, not "degenerate".
    w(
        "tri.ron",
        scene(
            "(name: \"t\", shape: Triangle(a: (-1e30, 0, 0), b: (1e30, 0, 0), c: (0, 1e30, 0)))",
            "",
        )
        .as_bytes(),
    );
    assert_eq!(
        err(&["check", "tri.ron"]).trim_end(),
        "error: tri.ron: entity \"t\": shape.a: [-1e30, 0.0, 0.0] is outside the working range: components must be within ±1e6"
    );
}

/// Files in `dir` that are temp files (ours or anyone's `.tmp`).
fn temps(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".tmp"))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn ctrl_c_during_render_leaves_no_temp_file_and_exits_130() {
    let tmp = tempfile::tempdir().unwrap();
    // Frames that take a few milliseconds each, so signals land in every phase: between
    // tiles, while a frame is encoded and while it is written.
    let text = scene("", "Point(position: (2, 4, 3), intensity: 20)").replace(
        "width: 16, height: 12, samples: 1)",
        "width: 96, height: 64, samples: 4, frames: (start: 0, end: 400))",
    );
    std::fs::write(tmp.path().join("s.ron"), text).unwrap();
    let out = tmp.path().join("o");
    for round in 0..8u64 {
        let _ = std::fs::remove_dir_all(&out);
        let child = Command::new(env!("CARGO_BIN_EXE_kinescope"))
            .args(["render", "s.ron", "--out", "o"])
            .current_dir(tmp.path())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Wait for the first frame, then a little longer each round.
        let start = Instant::now();
        while !out.join("frame_0000.png").exists() {
            assert!(start.elapsed() < SECS, "no frame written");
            std::thread::sleep(Duration::from_millis(2));
        }
        std::thread::sleep(Duration::from_millis(3 * round));
        let (code, stderr) = interrupt(child);
        assert_eq!(code, Some(130), "round {round}: {stderr}");
        assert_eq!(
            stderr.trim_end(),
            "error: render cancelled",
            "round {round}"
        );
        assert_eq!(temps(&out), Vec::<String>::new(), "round {round}");
        // Every frame on disk is whole.
        for e in std::fs::read_dir(&out).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_none_or(|x| x != "png") {
                continue;
            }
            let img = image::open(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            assert_eq!((img.width(), img.height()), (96, 64));
        }
    }
}

#[test]
fn stale_temp_files_of_ours_are_removed_when_a_render_starts_and_others_kept() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.ron"), scene("", "")).unwrap();
    let out = tmp.path().join("o");
    std::fs::create_dir(&out).unwrap();
    let hour_ago = std::time::SystemTime::now() - Duration::from_secs(3600);
    let make = |name: &str, old: bool| {
        let f = std::fs::File::create(out.join(name)).unwrap();
        if old {
            f.set_modified(hour_ago).unwrap();
        }
    };
    make(".frame_0003.png.Ab12Cd.kinescope.tmp", true); // ours, stale
    make(".frame_0004.png.4242.7.tmp", true); // an earlier version's, stale
    make(".frame_0005.png.Xy34Zw.kinescope.tmp", false); // being written by another host
    make("notes.tmp", true); // not ours
    make(".vimrc.tmp", true); // not ours
    let r = run(
        tmp.path(),
        &["render", "s.ron", "--out", "o"],
        None,
        &[],
        SECS,
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let mut left = temps(&out);
    left.sort();
    assert_eq!(
        left,
        [
            ".frame_0005.png.Xy34Zw.kinescope.tmp",
            ".vimrc.tmp",
            "notes.tmp"
        ]
    );
    assert!(out.join("frame_0000.png").exists());
}

#[test]
fn textures_far_out_in_uv_or_space_render_without_overflow() {
    // Found by the fuzzer: an image map's scale of 1e29 sent texel indices to i64::MAX,
    // and the bilinear neighbour overflowed. Checker parity and the noise lattice had
    // the same sum.
    let tmp = tempfile::tempdir().unwrap();
    let png = tmp.path().join("t.png");
    image::RgbImage::from_pixel(4, 4, image::Rgb([200, 100, 50]))
        .save(&png)
        .unwrap();
    let text = "Scene(version: 1, render: (width: 8, height: 6, samples: 1),\n camera: (position: (0, 1, 5), look_at: (0, 0, 0)),\n materials: [\n  (name: \"img\", diffuse: Image(path: \"t.png\", scale: (1e29, -1e29))),\n  (name: \"check\", diffuse: Checker(even: (1, 1, 1), odd: (0, 0, 0), size: 1e-30)),\n  (name: \"marble\", diffuse: Marble(a: (1, 1, 1), b: (0, 0, 0), scale: 1e30)),\n ],\n lights: [Directional(direction: (0, -1, 0))],\n entities: [\n  (name: \"a\", shape: Sphere(radius: 1.0), material: \"img\", transform: (translate: (-1.5, 0, 0))),\n  (name: \"b\", shape: Sphere(radius: 1.0), material: \"check\"),\n  (name: \"c\", shape: Sphere(radius: 1.0), material: \"marble\", transform: (translate: (1.5, 0, 0))),\n ])\n";
    std::fs::write(tmp.path().join("s.ron"), text).unwrap();
    let mut stage = kinescope::load_file(&tmp.path().join("s.ron")).unwrap();
    let (film, _) =
        kinescope::pipeline::render_film(&mut stage, &kinescope::Job::new(), 0).unwrap();
    assert!(film.pixels.iter().all(|p| p.is_finite()));
    // Each sphere (left, middle, right third of the frame) is lit from above.
    for (x0, x1) in [(0, 3), (3, 5), (5, 8)] {
        let lit: f32 = (x0..x1)
            .flat_map(|x| (0..6).map(move |y| (x, y)))
            .map(|(x, y)| film.get(x, y).element_sum())
            .sum();
        assert!(lit > 0.0, "columns {x0}..{x1} are black");
    }
}

#[test]
fn a_closed_stdout_ends_the_run_quietly() {
    // Found in review: `kinescope render … | head -1` panicked in `println!`.
    let tmp = tempfile::tempdir().unwrap();
    let text = scene("", "").replace("samples: 1)", "samples: 1, frames: (start: 0, end: 3))");
    std::fs::write(tmp.path().join("s.ron"), text).unwrap();
    for args in [&["render", "s.ron", "--out", "o"][..], &["check", "s.ron"]] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_kinescope"))
            .args(args)
            .current_dir(tmp.path())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take()); // the reader is gone before anything is printed
        let status = child.wait().unwrap();
        let mut stderr = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut stderr)
            .unwrap();
        assert_eq!(status.code(), Some(0), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
    assert_eq!(temps(&tmp.path().join("o")), Vec::<String>::new());
}
