//! Captures the git commit the binary is built from (for `kinescope --version` and the
//! bench report). Packagers building outside a git checkout may set `KINESCOPE_COMMIT`.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
}

fn main() {
    println!("cargo:rerun-if-env-changed=KINESCOPE_COMMIT");
    let commit = std::env::var("KINESCOPE_COMMIT")
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| git(&["rev-parse", "HEAD"]))
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=KINESCOPE_COMMIT={commit}");
    // Rebuild when HEAD moves: HEAD itself (a checkout) and the ref it names (a commit).
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        println!("cargo:rerun-if-changed={dir}/HEAD");
        println!("cargo:rerun-if-changed={dir}/packed-refs");
        if let Some(head) = git(&["symbolic-ref", "-q", "HEAD"]) {
            let common = git(&["rev-parse", "--git-common-dir"]).unwrap_or(dir.clone());
            let common = if std::path::Path::new(&common).is_absolute() {
                common
            } else {
                format!(
                    "{}/{common}",
                    std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default()
                )
            };
            println!("cargo:rerun-if-changed={common}/{head}");
        }
    }
}
