//! Frame lists and shards through the binary: the frames each form names, N processes
//! (run at once by `xargs -P`) rendering a list between them byte for byte as one
//! process does, the scheduler's variables, and the errors for partial ones.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

const SCHEDULER_VARS: [&str; 6] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "JOB_COMPLETION_INDEX",
    "KINESCOPE_SHARDS",
];

/// A tiny moving scene of frames 0..12 (every frame differs).
const SCENE: &str = r#"Scene(
    version: 1,
    render: (width: 16, height: 12, samples: 2, frames: (start: 0, end: 12), background: (0.3, 0.4, 0.6)),
    camera: (position: (0.0, 1.0, 4.0), look_at: (0.0, 0.5, 0.0)),
    materials: [(name: "m", diffuse: Rgb(0.8, 0.3, 0.2))],
    lights: [Point(position: (2.0, 4.0, 3.0), intensity: 40.0)],
    entities: [
        (name: "ground", shape: Plane(normal: (0.0, 1.0, 0.0)), material: "m"),
        (name: "ball", shape: Sphere(radius: 0.4), material: "m",
         transform: (translate: (-1.0, 0.5, 0.0)), motion: (velocity: (4.0, 0.0, 0.0))),
    ],
)
"#;

/// An environment variable and its value.
type Var<'a> = (&'a str, &'a str);

/// Runs `kinescope ARGS` in `dir` with the scheduler's variables set as `env` says
/// (and no others).
fn kinescope(dir: &Path, args: &[&str], env: &[Var]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_kinescope"));
    c.args(args).current_dir(dir);
    for v in SCHEDULER_VARS {
        c.env_remove(v);
    }
    c.envs(env.iter().copied());
    c.output().unwrap()
}

/// The frames in `dir/sub`, by number, with their bytes.
fn frames_in(dir: &Path) -> BTreeMap<u32, Vec<u8>> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return BTreeMap::new();
    };
    entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let n = name
                .strip_prefix("frame_")?
                .strip_suffix(".png")?
                .parse()
                .ok()?;
            Some((n, std::fs::read(e.path()).unwrap()))
        })
        .collect()
}

fn setup() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.ron"), SCENE).unwrap();
    dir
}

#[test]
fn each_form_of_frame_list_renders_exactly_its_frames() {
    let dir = setup();
    for (list, want) in [
        ("1,3,5-7", vec![1, 3, 5, 6, 7]),
        ("0..12:4", vec![0, 4, 8]),
        ("2..=4", vec![2, 3, 4]),
        ("9,2,9", vec![2, 9]),
    ] {
        let out = format!("o-{}", list.replace([',', '.', ':', '='], "_"));
        let r = kinescope(
            dir.path(),
            &["render", "s.ron", "--frames", list, "--out", &out],
            &[],
        );
        assert!(
            r.status.success(),
            "{list}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        let got: Vec<u32> = frames_in(&dir.path().join(&out)).into_keys().collect();
        assert_eq!(got, want, "{list}");
    }
    let r = kinescope(
        dir.path(),
        &["render", "s.ron", "--frames", "1,3,50", "--out", "o"],
        &[],
    );
    assert!(r.status.success());
    assert_eq!(
        String::from_utf8_lossy(&r.stderr),
        "warning: frames 1,3,50 reach outside the scene's own frames 0..12: 3 frame(s) will be rendered\n"
    );
    let r = kinescope(dir.path(), &["render", "s.ron", "--frames", "3-1"], &[]);
    assert_eq!(r.status.code(), Some(2), "a usage error");
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("`3-1`: it ends (1) before it starts (3)"),
        "{err}"
    );
}

#[test]
fn n_processes_at_once_render_a_list_byte_for_byte_as_one_does() {
    let dir = setup();
    let list = "0..12,15-17";
    let r = kinescope(
        dir.path(),
        &["render", "s.ron", "--frames", list, "--out", "one"],
        &[],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let single = frames_in(&dir.path().join("one"));
    assert_eq!(single.len(), 15);
    for n in [1u32, 3, 4, 20] {
        for mode in ["interleave", "chunk"] {
            let out = format!("n{n}-{mode}");
            // All N at once, as a farm runs them, into one folder.
            let script = format!(
                "seq 0 {} | xargs -P {n} -I{{}} '{}' render s.ron --frames {list} --shard {{}}/{n} --shard-mode {mode} --out {out}",
                n - 1,
                env!("CARGO_BIN_EXE_kinescope"),
            );
            let r = Command::new("sh")
                .args(["-c", &script])
                .current_dir(dir.path())
                .output()
                .unwrap();
            assert!(
                r.status.success(),
                "{n} {mode}: {}",
                String::from_utf8_lossy(&r.stderr)
            );
            let stdout = String::from_utf8_lossy(&r.stdout);
            assert_eq!(stdout.matches("shard ").count(), n as usize, "{stdout}");
            if n > 15 {
                assert_eq!(
                    stdout
                        .matches("no frames (more shards than frames)")
                        .count(),
                    (n - 15) as usize
                );
            }
            let sharded = frames_in(&dir.path().join(&out));
            assert!(
                sharded == single,
                "{n} {mode}: the sharded frames differ from one process's"
            );
        }
    }
}

#[test]
fn each_shard_renders_its_part_and_says_which() {
    let dir = setup();
    let r = kinescope(
        dir.path(),
        &["render", "s.ron", "--shard", "1/3", "--out", "a"],
        &[],
    );
    assert!(r.status.success());
    assert!(
        String::from_utf8_lossy(&r.stdout)
            .starts_with("shard 1/3: 4 of the 12 frame(s): 1..=10:3\n")
    );
    assert_eq!(
        frames_in(&dir.path().join("a"))
            .into_keys()
            .collect::<Vec<_>>(),
        [1, 4, 7, 10]
    );
    let r = kinescope(
        dir.path(),
        &[
            "render",
            "s.ron",
            "--shard",
            "2/3",
            "--shard-mode",
            "chunk",
            "--out",
            "b",
        ],
        &[],
    );
    assert!(r.status.success());
    assert_eq!(
        frames_in(&dir.path().join("b"))
            .into_keys()
            .collect::<Vec<_>>(),
        [8, 9, 10, 11]
    );
}

#[test]
fn scheduler_variables_pick_the_shard_and_partial_ones_are_refused() {
    let dir = setup();
    let cases: [(&[Var], Vec<u32>); 3] = [
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ],
            vec![1, 5, 9],
        ),
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "7"),
                ("SLURM_ARRAY_TASK_MIN", "5"),
                ("SLURM_ARRAY_TASK_MAX", "8"),
            ],
            vec![2, 6, 10],
        ),
        (
            &[("JOB_COMPLETION_INDEX", "3"), ("KINESCOPE_SHARDS", "4")],
            vec![3, 7, 11],
        ),
    ];
    for (i, (env, want)) in cases.iter().enumerate() {
        let out = format!("e{i}");
        let r = kinescope(dir.path(), &["render", "s.ron", "--out", &out], env);
        assert!(
            r.status.success(),
            "{env:?}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        assert_eq!(
            &frames_in(&dir.path().join(&out))
                .into_keys()
                .collect::<Vec<_>>(),
            want,
            "{env:?}"
        );
    }
    // Flags win over the variables.
    let r = kinescope(
        dir.path(),
        &["render", "s.ron", "--shard", "0/1", "--out", "f"],
        &[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ],
    );
    assert!(r.status.success());
    assert_eq!(frames_in(&dir.path().join("f")).len(), 12);
    // A Kubernetes pod given its count by flag.
    let r = kinescope(
        dir.path(),
        &["render", "s.ron", "--shards", "6", "--out", "k"],
        &[("JOB_COMPLETION_INDEX", "5")],
    );
    assert!(r.status.success());
    assert_eq!(
        frames_in(&dir.path().join("k"))
            .into_keys()
            .collect::<Vec<_>>(),
        [5, 11]
    );
    for (env, args, message) in [
        (
            &[("SLURM_ARRAY_TASK_ID", "1")][..],
            &[][..],
            "error: --shard: SLURM_ARRAY_TASK_ID=1 is set without SLURM_ARRAY_TASK_COUNT or SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_MAX: the shard count is unknown\n",
        ),
        (
            &[("JOB_COMPLETION_INDEX", "1")][..],
            &[][..],
            "error: --shard: JOB_COMPLETION_INDEX=1 is set but the shard count is not: give --shards N or set KINESCOPE_SHARDS (the Job's completions)\n",
        ),
        (
            &[("KINESCOPE_SHARDS", "3")][..],
            &[][..],
            "error: --shard: 3 shards, but which one is this? Give --shard I/3, or run it as a Slurm array task or a Kubernetes Indexed Job\n",
        ),
        (
            &[][..],
            &["--shard", "3/3"][..],
            "error: --shard: `3/3`: shard 3 of 3 does not exist (shards count from 0 to 2)\n",
        ),
        (
            &[][..],
            &["--shard", "1/3", "--shards", "4"][..],
            "error: --shard 1/3 and --shards 4 disagree\n",
        ),
    ] {
        let mut all = vec!["render", "s.ron", "--out", "x"];
        all.extend_from_slice(args);
        let r = kinescope(dir.path(), &all, env);
        assert_eq!(r.status.code(), Some(1), "{env:?} {args:?}");
        assert_eq!(
            String::from_utf8_lossy(&r.stderr),
            message,
            "{env:?} {args:?}"
        );
    }
    assert!(
        !dir.path().join("x").exists(),
        "nothing rendered on a refused shard"
    );
}

fn manifest(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap()
}

#[test]
fn a_killed_render_resumes_without_redoing_finished_frames() {
    let dir = setup();
    // Slow enough per frame to be killed part-way.
    let slow = SCENE.replace(
        "width: 16, height: 12, samples: 2",
        "width: 64, height: 48, samples: 256",
    );
    std::fs::write(dir.path().join("s.ron"), &slow).unwrap();
    let r = kinescope(dir.path(), &["render", "s.ron", "--out", "whole"], &[]);
    assert!(r.status.success());
    let whole = frames_in(&dir.path().join("whole"));
    assert_eq!(whole.len(), 12);
    let m = manifest(&dir.path().join("whole"));
    assert_eq!(m["format"], 2);
    assert_eq!(m["scene"], "s.ron");
    assert_eq!(m["settings"]["samples"], 256);
    assert_eq!(m["frames"].as_object().unwrap().len(), 12);
    for (n, bytes) in &whole {
        let e = &m["frames"][n.to_string()];
        let f = &e["files"][0];
        assert_eq!(e["files"].as_array().unwrap().len(), 1);
        assert_eq!(f["file"], format!("frame_{n:04}.png"));
        assert_eq!(f["bytes"], bytes.len());
        assert_eq!(f["sha256"], kinescope::manifest::sha256(bytes));
        assert!(e["rays"].as_u64().unwrap() > 0);
    }

    // Killed (SIGKILL: no chance to tidy up) once a few frames are on disk.
    let mut child = Command::new(env!("CARGO_BIN_EXE_kinescope"))
        .args(["render", "s.ron", "--out", "seq"])
        .current_dir(dir.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    let recorded = |dir: &Path| {
        std::fs::read(dir.join("manifest.json"))
            .ok()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
            .map_or(0, |m| m["frames"].as_object().map_or(0, |f| f.len()))
    };
    // (A frame is on disk a moment before the manifest records it.)
    while recorded(&dir.path().join("seq")) < 3 {
        assert!(start.elapsed() < std::time::Duration::from_secs(120));
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = manifest(&dir.path().join("seq"));
    let done = before["frames"].as_object().unwrap().len();
    assert!((3..12).contains(&done), "{done} frames done when killed");

    let r = kinescope(
        dir.path(),
        &["render", "s.ron", "--out", "seq", "--resume"],
        &[],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        stdout.starts_with(&format!(
            "resume: {done} of 12 frame(s) already rendered in seq\n"
        )),
        "{stdout}"
    );
    assert_eq!(
        stdout.matches("frame ").count(),
        12 - done,
        "only the missing frames render: {stdout}"
    );
    assert!(
        frames_in(&dir.path().join("seq")) == whole,
        "the resumed sequence is the whole one"
    );
    let after = manifest(&dir.path().join("seq"));
    for (n, e) in before["frames"].as_object().unwrap() {
        assert_eq!(&after["frames"][n], e, "frame {n}: not rendered again");
    }
    let temps = std::fs::read_dir(dir.path().join("seq"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .count();
    assert!(temps <= 1, "at most the killed frame's temp file is left");

    // A damaged frame is rendered again, and only it.
    let f5 = dir.path().join("seq/frame_0005.png");
    std::fs::write(&f5, b"not a png").unwrap();
    let r = kinescope(
        dir.path(),
        &["render", "s.ron", "--out", "seq", "--resume"],
        &[],
    );
    assert!(
        String::from_utf8_lossy(&r.stdout)
            .starts_with("resume: 11 of 12 frame(s) already rendered")
    );
    assert!(frames_in(&dir.path().join("seq")) == whole);

    // Another scene (or other settings) renders everything again.
    std::fs::write(
        dir.path().join("s.ron"),
        slow.replace("Rgb(0.8, 0.3, 0.2)", "Rgb(0.2, 0.3, 0.8)"),
    )
    .unwrap();
    let r = kinescope(
        dir.path(),
        &["render", "s.ron", "--out", "seq", "--resume", "--spp", "4"],
        &[],
    );
    assert!(
        String::from_utf8_lossy(&r.stdout).starts_with("resume: 0 of 12 frame(s) already rendered")
    );
    let redone = frames_in(&dir.path().join("seq"));
    assert!(redone.iter().all(|(n, b)| whole[n] != *b));
}

#[test]
fn shards_keep_a_manifest_each_and_resume_from_all_of_them() {
    let dir = setup();
    for i in 0..3 {
        let shard = format!("{i}/3");
        let r = kinescope(
            dir.path(),
            &["render", "s.ron", "--shard", &shard, "--out", "o"],
            &[],
        );
        assert!(r.status.success());
    }
    let names: Vec<String> = {
        let mut v: Vec<String> = std::fs::read_dir(dir.path().join("o"))
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("manifest"))
            .collect();
        v.sort();
        v
    };
    assert_eq!(
        names,
        [
            "manifest.shard-0-of-3.json",
            "manifest.shard-1-of-3.json",
            "manifest.shard-2-of-3.json"
        ]
    );
    let r = kinescope(
        dir.path(),
        &["render", "s.ron", "--out", "o", "--resume"],
        &[],
    );
    assert!(
        String::from_utf8_lossy(&r.stdout)
            .starts_with("resume: 12 of 12 frame(s) already rendered")
    );
}
