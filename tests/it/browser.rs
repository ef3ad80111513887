//! The live view in a real browser: Debian's Chromium, headless, driven by
//! `tests/browser/live.mjs` (playwright-core from the npm registry). `.ci/run` installs
//! both; elsewhere the test fails with what to install, or is skipped with
//! `KINESCOPE_SKIP_BROWSER=1`. Every step has a deadline, so a stuck browser fails the
//! test instead of hanging it.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::serve::Served;

fn scene(tint: &str) -> String {
    format!(
        r#"Scene(
    version: 1,
    render: (width: 160, height: 90, samples: 16, background: (0.5, 0.6, 0.8)),
    camera: (position: (0.0, 1.0, 4.0), look_at: (0.0, 0.5, 0.0)),
    materials: [
        (name: "ball", diffuse: Rgb({tint})),
        (name: "floor", diffuse: Checker(even: (0.8, 0.8, 0.8), odd: (0.2, 0.2, 0.2), size: 0.5)),
    ],
    lights: [Point(position: (2.0, 4.0, 3.0), intensity: 60.0)],
    entities: [
        (name: "ground", shape: Plane(normal: (0.0, 1.0, 0.0)), material: "floor"),
        (name: "ball", shape: Sphere(radius: 0.8), material: "ball", transform: (translate: (0.0, 0.8, 0.0))),
    ],
)
"#
    )
}

fn found(program: &str, arg: &str) -> bool {
    Command::new(program)
        .arg(arg)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn the_page_shows_edits_and_errors_in_headless_chromium() {
    if std::env::var_os("KINESCOPE_SKIP_BROWSER").is_some() {
        eprintln!("skipped: KINESCOPE_SKIP_BROWSER is set");
        return;
    }
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    assert!(
        Path::new(&chromium).exists() && found("node", "--version"),
        "the browser test needs Chromium at {chromium} (apt-get install chromium, or set CHROMIUM) \
         and Node.js on PATH; `bash .ci/run` installs them. KINESCOPE_SKIP_BROWSER=1 skips it."
    );
    let browser_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/browser");
    if !browser_dir.join("node_modules/playwright-core").exists() {
        let ok = Command::new("npm")
            .args(["ci", "--no-audit", "--no-fund"])
            .current_dir(&browser_dir)
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "npm ci in {} failed", browser_dir.display());
    }

    let served = Served::start(&scene("0.9, 0.2, 0.1"));
    let broken = scene("0.9, 0.2, 0.1").replace("samples: 16,", "samples: 16,,");
    let frames = scene("0.9, 0.2, 0.1")
        .replace(
            "samples: 16,",
            "samples: 4, fps: 8.0, frames: (start: 0, end: 3),",
        )
        .replace(
            "transform: (translate: (0.0, 0.8, 0.0))",
            "transform: (translate: (0.0, 0.8, 0.0)), motion: (velocity: (1.0, 0.0, 0.0))",
        );
    for (file, text) in [
        ("edit.txt", scene("0.1, 0.3, 0.9")),
        ("broken.txt", broken),
        ("frames.txt", frames),
    ] {
        std::fs::write(served.path(file), text).unwrap();
    }
    let url = format!("http://{}/", served.addr);

    let target = Path::new(env!("CARGO_MANIFEST_DIR")).join("target");
    let shot = target.join("browser-live.png");
    let start = Instant::now();
    let mut node = Command::new("node")
        .arg(browser_dir.join("live.mjs"))
        .arg(&url)
        .args(["scene.ron", "edit.txt", "broken.txt", "frames.txt"].map(|f| served.path(f)))
        .arg(&shot)
        .env("CHROMIUM", &chromium)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The script has its own deadline; this one catches a script that cannot start.
    let limit = Duration::from_secs(300);
    let status = loop {
        if let Some(s) = node.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > limit {
            let _ = node.kill();
            break None;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let out = node.wait_with_output().unwrap();
    drop(served);
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let status = status.unwrap_or_else(|| panic!("the browser script ran past {limit:?}:\n{log}"));
    assert!(
        status.success(),
        "the browser check failed ({status}):\n{log}"
    );
    assert!(log.contains("error cleared by the fix"), "{log}");
    assert!(log.contains("play stepped through frames 1, 2, 0"), "{log}");
    assert!(std::fs::metadata(&shot).is_ok_and(|m| m.len() > 1000));
}
