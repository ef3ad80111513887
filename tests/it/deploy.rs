//! The deployment files under deploy/: the Kubernetes Indexed Job (one pod per shard over
//! one shared ReadWriteMany claim), the Slurm array script (one task per shard, requeued
//! tasks resume; also run through bash as Slurm would run a task), the Dockerfile (a
//! builder stage and a runtime stage holding its binary), and that they agree with each
//! other (scene paths, user).

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

use serde::Deserialize;
use serde_json::Value;

const JOB_YAML: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/deploy/kubernetes/render-job.yaml"
);
const SBATCH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/slurm/render.sbatch");
const SMOKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/slurm/smoke.sh");
const DOCKERFILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/Dockerfile");

fn read(path: &str) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

// ------------------------------------------------------------------ Kubernetes

/// Every (non-empty) document of a YAML stream.
fn yaml_documents(text: &str) -> Vec<Value> {
    serde_yaml_ng::Deserializer::from_str(text)
        .map(|doc| Value::deserialize(doc).unwrap_or_else(|e| panic!("bad YAML: {e}")))
        .filter(|v| !v.is_null())
        .collect()
}

/// A list of strings (Kubernetes wants `command`, `args` and env values as strings:
/// an unquoted `- 4` is rejected by the API server, so it fails here too).
fn strings(v: &Value, what: &str) -> Vec<String> {
    match v {
        Value::Null => Vec::new(),
        Value::Array(a) => a
            .iter()
            .map(|s| match s {
                Value::String(s) => s.clone(),
                other => panic!("{what}: {other} is not a string"),
            })
            .collect(),
        other => panic!("{what} is not a list: {other}"),
    }
}

/// The values of `--name V` and `--name=V` in an argument list.
fn flag_values<'a>(args: &'a [String], name: &str) -> Vec<&'a str> {
    let mut out = Vec::new();
    for (i, a) in args.iter().enumerate() {
        if a == name {
            let v = args
                .get(i + 1)
                .unwrap_or_else(|| panic!("{name} has no value"));
            out.push(v.as_str());
        } else if let Some(v) = a.strip_prefix(name).and_then(|r| r.strip_prefix('=')) {
            out.push(v);
        }
    }
    out
}

/// The one value of a flag that must be given once.
fn one_flag<'a>(args: &'a [String], name: &str) -> &'a str {
    match flag_values(args, name)[..] {
        [v] => v,
        ref vs => panic!("{name} given {} times in {args:?}", vs.len()),
    }
}

/// The Job's document, its PVC documents and its one container's argv (ENTRYPOINT
/// `kinescope` first unless the container sets `command`).
struct K8s {
    docs: Vec<Value>,
    job: Value,
    argv: Vec<String>,
}

fn kubernetes() -> K8s {
    let docs = yaml_documents(&read(JOB_YAML));
    let jobs: Vec<&Value> = docs.iter().filter(|d| d["kind"] == "Job").collect();
    assert_eq!(jobs.len(), 1, "one Job in {JOB_YAML}");
    let job = jobs[0].clone();
    let containers = job["spec"]["template"]["spec"]["containers"]
        .as_array()
        .expect("the pod template has containers");
    assert_eq!(containers.len(), 1, "one container (the renderer)");
    let c = &containers[0];
    let command = strings(&c["command"], "command");
    let mut argv = if command.is_empty() {
        vec!["kinescope".to_string()]
    } else {
        command
    };
    argv.extend(strings(&c["args"], "args"));
    K8s { docs, job, argv }
}

#[test]
fn kubernetes_job_is_an_indexed_job_of_one_pod_per_shard() {
    let K8s { job, argv, .. } = kubernetes();
    assert_eq!(job["apiVersion"], "batch/v1");
    assert_eq!(job["kind"], "Job");
    let spec = &job["spec"];
    assert_eq!(
        spec["completionMode"], "Indexed",
        "JOB_COMPLETION_INDEX is only set in Indexed mode"
    );
    let completions = spec["completions"]
        .as_u64()
        .expect("completions: a number (the shard count)");
    assert!(completions >= 2, "completions {completions}: shards");
    assert_eq!(
        spec["parallelism"].as_u64(),
        Some(completions),
        "parallelism = completions: every shard at once"
    );
    assert!(
        spec["backoffLimit"].as_u64().is_some_and(|b| b > 0),
        "a failed pod is retried (backoffLimit > 0): {}",
        spec["backoffLimit"]
    );
    let pod = &spec["template"]["spec"];
    assert!(
        matches!(pod["restartPolicy"].as_str(), Some("Never" | "OnFailure")),
        "a Job's pods need restartPolicy Never or OnFailure: {}",
        pod["restartPolicy"]
    );

    // kinescope render SCENE ... --resume, with the shard count = completions.
    assert!(
        argv[0] == "kinescope" || argv[0].ends_with("/kinescope"),
        "{argv:?}"
    );
    assert_eq!(argv[1], "render", "{argv:?}");
    assert!(
        argv.iter().any(|a| a == "--resume"),
        "a retried pod must resume: {argv:?}"
    );
    assert!(
        !argv
            .iter()
            .any(|a| a == "--shard" || a.starts_with("--shard=")),
        "no --shard: the pod's shard is its JOB_COMPLETION_INDEX: {argv:?}"
    );
    let container = &pod["containers"][0];
    let env = container["env"].as_array().cloned().unwrap_or_default();
    let env_names: Vec<&str> = env.iter().filter_map(|e| e["name"].as_str()).collect();
    for set_by_the_scheduler in ["JOB_COMPLETION_INDEX", "SLURM_ARRAY_TASK_ID"] {
        assert!(
            !env_names.contains(&set_by_the_scheduler),
            "{set_by_the_scheduler} must not be set by hand"
        );
    }
    let mut counts: Vec<String> = flag_values(&argv, "--shards")
        .into_iter()
        .map(String::from)
        .collect();
    for e in &env {
        if e["name"] == "KINESCOPE_SHARDS" {
            counts.push(
                e["value"]
                    .as_str()
                    .expect("KINESCOPE_SHARDS: a string value")
                    .to_string(),
            );
        }
    }
    assert!(
        !counts.is_empty(),
        "the shard count is passed (--shards or KINESCOPE_SHARDS): {argv:?}"
    );
    for n in counts {
        assert_eq!(
            n.parse::<u64>().ok(),
            Some(completions),
            "shard count {n:?} vs completions {completions}"
        );
    }
    // Every $(VAR) Kubernetes expands in the arguments is one of the container's env.
    for a in &argv {
        let mut rest = a.as_str();
        while let Some(start) = rest.find("$(") {
            let end = rest[start..].find(')').expect("$( closed") + start;
            let name = &rest[start + 2..end];
            assert!(
                env_names.contains(&name),
                "{a}: $({name}) is not in the container's env {env_names:?}"
            );
            rest = &rest[end..];
        }
    }
    let requests = &container["resources"]["requests"];
    assert!(
        !requests["cpu"].is_null() && !requests["memory"].is_null(),
        "CPU and memory requests: {requests}"
    );
}

#[test]
fn kubernetes_pods_share_one_read_write_many_claim_holding_the_output() {
    let K8s { docs, job, argv } = kubernetes();
    let pod = &job["spec"]["template"]["spec"];
    let out = one_flag(&argv, "--out");
    assert!(out.starts_with('/'), "--out {out}: an absolute path");
    let mounts = pod["containers"][0]["volumeMounts"]
        .as_array()
        .expect("volumeMounts");
    let holding: Vec<&Value> = mounts
        .iter()
        .filter(|m| {
            m["mountPath"]
                .as_str()
                .is_some_and(|p| p != "/" && Path::new(out).starts_with(p))
        })
        .collect();
    assert_eq!(
        holding.len(),
        1,
        "exactly one volume mount holds --out {out}: {mounts:?}"
    );
    let mount = holding[0];
    assert_ne!(mount["readOnly"], true, "the output mount is writable");
    let volume_name = mount["name"].as_str().expect("the mount names a volume");
    let volumes: Vec<&Value> = pod["volumes"]
        .as_array()
        .expect("volumes")
        .iter()
        .filter(|v| v["name"] == volume_name)
        .collect();
    assert_eq!(volumes.len(), 1, "one volume named {volume_name}");
    let claim = volumes[0]["persistentVolumeClaim"]["claimName"]
        .as_str()
        .unwrap_or_else(|| panic!("volume {volume_name} is a PersistentVolumeClaim"));
    let pvcs: Vec<&Value> = docs
        .iter()
        .filter(|d| d["kind"] == "PersistentVolumeClaim" && d["metadata"]["name"] == claim)
        .collect();
    assert_eq!(pvcs.len(), 1, "the claim {claim} is defined in {JOB_YAML}");
    let pvc = pvcs[0];
    assert_eq!(pvc["apiVersion"], "v1");
    assert_eq!(
        pvc["metadata"]["namespace"], job["metadata"]["namespace"],
        "the claim and the Job in one namespace"
    );
    let modes = strings(&pvc["spec"]["accessModes"], "accessModes");
    assert!(
        modes.iter().any(|m| m == "ReadWriteMany"),
        "pods on different nodes mount the claim at once: ReadWriteMany, not {modes:?}"
    );
    assert!(
        !pvc["spec"]["resources"]["requests"]["storage"].is_null(),
        "the claim requests storage"
    );
}

// ------------------------------------------------------------------ Slurm

/// The `#SBATCH` directives sbatch reads: those before the script's first command (it
/// ignores any after), as (option, value).
fn sbatch_directives(text: &str) -> Vec<(String, Option<String>)> {
    let mut out = Vec::new();
    for line in text.lines().skip(1) {
        let line = line.trim();
        if let Some(d) = line.strip_prefix("#SBATCH") {
            let d = d.trim();
            let d = d.split_once(" #").map_or(d, |(d, _)| d).trim();
            let (k, v) = match d.split_once(['=', ' ']) {
                Some((k, v)) => (k.to_string(), Some(v.trim().to_string())),
                None => (d.to_string(), None),
            };
            out.push((k, v));
        } else if !(line.is_empty() || line.starts_with('#')) {
            break;
        }
    }
    out
}

fn directive<'a>(ds: &'a [(String, Option<String>)], name: &str) -> Option<&'a Option<String>> {
    ds.iter().find(|(k, _)| k == name).map(|(_, v)| v)
}

/// The task ids of an `--array` spec (`0-3`, `0-15%4`, `1,3,5-7`, `0-15:2`).
fn array_ids(spec: &str) -> Vec<u32> {
    let spec = spec.split('%').next().unwrap();
    let mut ids = BTreeSet::new();
    for part in spec.split(',') {
        let (range, step) = part.split_once(':').unwrap_or((part, "1"));
        let step: usize = step.parse().expect("array step");
        let (a, b) = range.split_once('-').unwrap_or((range, range));
        let (a, b): (u32, u32) = (
            a.parse().expect("array start"),
            b.parse().expect("array end"),
        );
        ids.extend((a..=b).step_by(step));
    }
    ids.into_iter().collect()
}

#[test]
fn array_ids_reads_slurms_forms() {
    assert_eq!(array_ids("0-3"), [0, 1, 2, 3]);
    assert_eq!(array_ids("0-3%2"), [0, 1, 2, 3]);
    assert_eq!(array_ids("0-6:3"), [0, 3, 6]);
    assert_eq!(array_ids("1,3,5-6"), [1, 3, 5, 6]);
}

/// The shard count of the script: its array `0-(N-1)`.
fn sbatch_shards(directives: &[(String, Option<String>)]) -> u32 {
    let spec = directive(directives, "--array")
        .expect("#SBATCH --array")
        .as_deref()
        .expect("--array has a value");
    let ids = array_ids(spec);
    let n = u32::try_from(ids.len()).unwrap();
    assert!(n >= 2, "--array={spec}: at least two shards");
    assert_eq!(
        ids,
        (0..n).collect::<Vec<_>>(),
        "--array={spec} must be 0-{}: task i is shard i of N, every shard once",
        n - 1
    );
    n
}

/// The script's render command: the logical line (continuations joined) running
/// `"$KINESCOPE" render`, as words.
fn sbatch_render_command(text: &str) -> Vec<String> {
    let joined = text.replace("\\\n", " ");
    let line = joined
        .lines()
        .find(|l| {
            let l = l.trim_start();
            !l.starts_with('#') && l.contains("\"$KINESCOPE\" render")
        })
        .expect("a line running \"$KINESCOPE\" render");
    line.split_whitespace().map(String::from).collect()
}

#[test]
fn sbatch_is_a_requeueable_array_of_one_task_per_shard_that_resumes() {
    let text = read(SBATCH);
    assert!(text.starts_with("#!/bin/bash"), "sbatch needs a shebang");
    let ds = sbatch_directives(&text);
    let all = text
        .lines()
        .filter(|l| l.trim_start().starts_with("#SBATCH"))
        .count();
    assert_eq!(
        ds.len(),
        all,
        "every #SBATCH line comes before the first command (sbatch ignores later ones)"
    );
    let shards = sbatch_shards(&ds);
    assert!(
        directive(&ds, "--requeue").is_some(),
        "#SBATCH --requeue: a task on a failed node runs again"
    );
    assert!(directive(&ds, "--no-requeue").is_none());
    let cpus: u32 = directive(&ds, "--cpus-per-task")
        .and_then(|v| v.as_deref())
        .expect("#SBATCH --cpus-per-task=N")
        .parse()
        .expect("--cpus-per-task: a number");
    assert!(cpus >= 1);

    let cmd = sbatch_render_command(&text);
    assert!(
        cmd.iter().any(|w| w == "--resume"),
        "a requeued task resumes: {cmd:?}"
    );
    for needed in ["--out", "--frames", "--threads"] {
        assert!(cmd.iter().any(|w| w == needed), "{needed} in {cmd:?}");
    }
    // The shard comes from SLURM_ARRAY_TASK_ID/COUNT; a flag would have to agree.
    for w in flag_values(&cmd, "--shards") {
        assert_eq!(w.parse::<u32>().ok(), Some(shards), "--shards {w}");
    }
    assert!(
        !cmd.iter()
            .any(|w| w == "--shard" || w.starts_with("--shard=")),
        "no --shard: Slurm's variables say which shard: {cmd:?}"
    );
    // --threads is the task's CPUs, directly or through a variable set from them.
    let threads = one_flag(&cmd, "--threads");
    let var = threads
        .trim_matches('"')
        .trim_start_matches('$')
        .trim_matches(['{', '}']);
    assert!(
        var == "SLURM_CPUS_PER_TASK"
            || text.lines().any(|l| {
                l.trim_start().starts_with(&format!("{var}=")) && l.contains("SLURM_CPUS_PER_TASK")
            }),
        "--threads {threads} comes from SLURM_CPUS_PER_TASK"
    );
    // The scene, output, frames and binary are overridable from the environment.
    for var in ["KINESCOPE", "SCENE", "OUT", "FRAMES"] {
        assert!(
            text.contains(&format!("{var}=\"${{{var}:-")),
            "{var} defaults with ${{{var}:-...}}"
        );
    }
}

/// Runs render.sbatch through bash as Slurm runs task `task` of an array `min..=max` of
/// `count` tasks.
#[cfg(unix)]
fn run_sbatch_task(
    dir: &Path,
    task: u32,
    (min, max, count): (u32, u32, u32),
    frames: &str,
) -> std::process::Output {
    Command::new("bash")
        .arg(SBATCH)
        .current_dir(dir)
        .env_remove("JOB_COMPLETION_INDEX")
        .env_remove("KINESCOPE_SHARDS")
        .env_remove("RENDER_ARGS")
        .env("SLURM_ARRAY_JOB_ID", "77")
        .env("SLURM_ARRAY_TASK_ID", task.to_string())
        .env("SLURM_ARRAY_TASK_MIN", min.to_string())
        .env("SLURM_ARRAY_TASK_MAX", max.to_string())
        .env("SLURM_ARRAY_TASK_COUNT", count.to_string())
        .env("SLURM_CPUS_PER_TASK", "1")
        .env("SLURM_SUBMIT_DIR", dir)
        .env("KINESCOPE", env!("CARGO_BIN_EXE_kinescope"))
        .env(
            "SCENE",
            concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/minimal.ron"),
        )
        .env("OUT", dir.join("frames"))
        .env("FRAMES", frames)
        .env("RENDER_ARGS", "--width 8 --height 6 --spp 1")
        .output()
        .unwrap()
}

/// The frames a shard manifest records.
#[cfg(unix)]
fn manifest_frames(path: &Path) -> BTreeSet<u32> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let m: Value = serde_json::from_str(&text).unwrap();
    m["frames"]
        .as_object()
        .expect("frames")
        .keys()
        .map(|k| k.parse().unwrap())
        .collect()
}

#[test]
#[cfg(unix)]
fn sbatch_task_renders_its_shard_of_the_array_and_resumes() {
    let n = sbatch_shards(&sbatch_directives(&read(SBATCH)));
    let dir = tempfile::tempdir().unwrap();
    let frames = format!("0..{}", 2 * n);
    let array = (0, n - 1, n);
    let last = n - 1;
    for task in [0, last] {
        let r = run_sbatch_task(dir.path(), task, array, &frames);
        assert!(
            r.status.success(),
            "task {task}: {}{}",
            String::from_utf8_lossy(&r.stdout),
            String::from_utf8_lossy(&r.stderr)
        );
        let manifest = dir
            .path()
            .join(format!("frames/manifest.shard-{task}-of-{n}.json"));
        assert_eq!(
            manifest_frames(&manifest),
            BTreeSet::from([task, task + n]),
            "task {task} of {n} renders frames {task} and {}",
            task + n
        );
    }
    // A requeued task finds its frames done and leaves them alone.
    let frame = dir.path().join(format!("frames/frame_{last:04}.png"));
    let before = std::fs::metadata(&frame).unwrap().modified().unwrap();
    let r = run_sbatch_task(dir.path(), last, array, &frames);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let after = std::fs::metadata(&frame).unwrap().modified().unwrap();
    assert_eq!(before, after, "--resume skipped the frame already rendered");
    let pngs = std::fs::read_dir(dir.path().join("frames"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".png"))
        .count();
    assert_eq!(pngs, 4, "tasks 0 and {last}: two frames each");

    // An array that does not start at 0 (or has gaps) is refused before any work.
    let r = run_sbatch_task(dir.path(), 1, (1, n, n), &frames);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains(&format!("the array must be 0-{last}")),
        "{err}"
    );
}

#[test]
#[cfg(unix)]
fn slurm_scripts_are_valid_bash() {
    for script in [SBATCH, SMOKE] {
        let r = Command::new("bash").args(["-n", script]).output().unwrap();
        assert!(
            r.status.success(),
            "{script}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
    }
}

// ------------------------------------------------------------------ Dockerfile

/// A Dockerfile instruction: keyword (upper case) and its arguments.
struct Instruction {
    op: String,
    args: String,
}

/// One build stage: its base image, its name and its instructions after FROM.
struct Stage {
    base: String,
    name: Option<String>,
    body: Vec<Instruction>,
}

fn dockerfile_stages(text: &str) -> Vec<Stage> {
    // Comment lines go first (also inside continued instructions), then continuations.
    let uncommented: Vec<&str> = text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .collect();
    let joined = uncommented.join("\n").replace("\\\n", " ");
    let mut stages: Vec<Stage> = Vec::new();
    for line in joined.lines().map(str::trim).filter(|l| !l.is_empty()) {
        let (op, args) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        let (op, args) = (op.to_ascii_uppercase(), args.trim().to_string());
        if op == "FROM" {
            let words: Vec<&str> = args
                .split_whitespace()
                .filter(|w| !w.starts_with("--"))
                .collect();
            let name = match words[..] {
                [_, kw, name] if kw.eq_ignore_ascii_case("as") => Some(name.to_string()),
                _ => None,
            };
            stages.push(Stage {
                base: words[0].to_string(),
                name,
                body: Vec::new(),
            });
        } else if let Some(stage) = stages.last_mut() {
            stage.body.push(Instruction { op, args });
        }
    }
    stages
}

/// A COPY's flags (`--from=x`) and its words (sources then destination).
fn copy_parts(args: &str) -> (Vec<&str>, Vec<&str>) {
    args.split_whitespace().partition(|w| w.starts_with("--"))
}

/// The final stage's copy of `scenes/`: its destination, e.g. `/scenes/`.
fn image_scenes_dir(stages: &[Stage]) -> String {
    let last = stages.last().unwrap();
    last.body
        .iter()
        .filter(|i| i.op == "COPY")
        .find_map(|i| {
            let (flags, words) = copy_parts(&i.args);
            let from_context = !flags.iter().any(|f| f.starts_with("--from"));
            (from_context && words.len() == 2 && words[0].trim_end_matches('/') == "scenes")
                .then(|| words[1].to_string())
        })
        .expect("the runtime stage copies scenes/ (whole: scenes reference their assets)")
}

#[test]
fn dockerfile_builds_in_one_stage_and_ships_the_binary_in_another() {
    let stages = dockerfile_stages(&read(DOCKERFILE));
    assert!(stages.len() >= 2, "a builder and a runtime stage");
    let (runtime, builders) = stages.split_last().unwrap();
    assert!(
        !runtime.base.starts_with("rust"),
        "the runtime image is not the Rust toolchain: {}",
        runtime.base
    );
    // The runtime stage copies kinescope from a stage that builds it.
    let copies: Vec<(&str, &str, &str)> = runtime
        .body
        .iter()
        .filter(|i| i.op == "COPY")
        .filter_map(|i| {
            let (flags, words) = copy_parts(&i.args);
            let from = flags.iter().find_map(|f| f.strip_prefix("--from="))?;
            match words[..] {
                [src, dst] if src.ends_with("/kinescope") || src == "kinescope" => {
                    Some((from, src, dst))
                }
                _ => None,
            }
        })
        .collect();
    assert_eq!(
        copies.len(),
        1,
        "the runtime stage copies the binary from the builder"
    );
    let (from, src, dst) = copies[0];
    let builder = builders
        .iter()
        .enumerate()
        .find(|(i, s)| s.name.as_deref() == Some(from) || i.to_string() == from)
        .map(|(_, s)| s)
        .unwrap_or_else(|| panic!("COPY --from={from}: no earlier stage of that name"));
    let runs: Vec<&str> = builder
        .body
        .iter()
        .filter(|i| i.op == "RUN")
        .map(|i| i.args.as_str())
        .collect();
    assert!(
        runs.iter().any(|r| r.contains("cargo build")
            && r.contains("--release")
            && r.contains("--locked")),
        "the builder runs cargo build --release --locked: {runs:?}"
    );
    assert!(
        src.ends_with("target/release/kinescope") || runs.iter().any(|r| r.contains(src)),
        "{src} is what the builder's cargo build made"
    );
    let installed = if dst.ends_with('/') {
        format!("{dst}kinescope")
    } else {
        dst.to_string()
    };
    assert!(
        ["/usr/local/bin/kinescope", "/usr/bin/kinescope"].contains(&installed.as_str()),
        "kinescope lands on PATH: {installed}"
    );
    let entrypoint = runtime
        .body
        .iter()
        .rfind(|i| i.op == "ENTRYPOINT")
        .expect("an ENTRYPOINT");
    let entrypoint: Vec<String> =
        serde_json::from_str(&entrypoint.args).expect("ENTRYPOINT in exec (JSON) form");
    assert_eq!(entrypoint, ["kinescope"]);
    let user = runtime
        .body
        .iter()
        .rfind(|i| i.op == "USER")
        .expect("the runtime stage sets USER");
    let uid = user.args.split(':').next().unwrap();
    assert!(uid != "root" && uid != "0", "runs as non-root: USER {uid}");
    image_scenes_dir(&stages);
}

#[test]
fn kubernetes_job_runs_a_scene_of_the_image_as_its_user() {
    let stages = dockerfile_stages(&read(DOCKERFILE));
    let scenes = image_scenes_dir(&stages);
    let K8s { job, argv, .. } = kubernetes();
    let scene = &argv[2];
    let rel = Path::new(scene)
        .strip_prefix(&scenes)
        .unwrap_or_else(|_| panic!("the Job's scene {scene} is in the image's {scenes}"));
    let in_repo = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(rel);
    assert!(in_repo.is_file(), "{scene}: no {in_repo:?}");
    let user = stages
        .last()
        .unwrap()
        .body
        .iter()
        .rfind(|i| i.op == "USER")
        .unwrap();
    let uid = user.args.split(':').next().unwrap();
    let run_as = &job["spec"]["template"]["spec"]["securityContext"]["runAsUser"];
    if let (Ok(uid), Some(run_as)) = (uid.parse::<u64>(), run_as.as_u64()) {
        assert_eq!(run_as, uid, "runAsUser is the image's user");
    }
}
