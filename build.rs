//! Captures the git commit the binary is built from (for `kinescope --version` and the
//! bench report). Packagers building outside a git checkout may set `KINESCOPE_COMMIT`.

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
}

/// Reruns this script when `path` changes; only for files that exist (cargo would rerun
/// it on every build for a missing one).
fn rerun_if_changed(path: &str) {
    if Path::new(path).exists() {
        println!("cargo:rerun-if-changed={path}");
    }
}

fn main() {
    println!("cargo:rerun-if-env-changed=KINESCOPE_COMMIT");
    let commit = std::env::var("KINESCOPE_COMMIT")
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| git(&["rev-parse", "HEAD"]))
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=KINESCOPE_COMMIT={commit}");
    // Rebuild when HEAD moves: HEAD itself (a checkout) and the ref it names (a commit),
    // loose or packed.
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        rerun_if_changed(&format!("{dir}/HEAD"));
        let common = git(&["rev-parse", "--git-common-dir"]).unwrap_or(dir.clone());
        let common = if Path::new(&common).is_absolute() {
            common
        } else {
            let manifest = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default();
            format!("{manifest}/{common}")
        };
        rerun_if_changed(&format!("{common}/packed-refs"));
        if let Some(head) = git(&["symbolic-ref", "-q", "HEAD"]) {
            rerun_if_changed(&format!("{common}/{head}"));
        }
    }
}
