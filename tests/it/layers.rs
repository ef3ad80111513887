//! The architecture's one-way dependencies, checked on the source: each layer names only
//! the layers below it (scene → ecs → frame → render), the renderer cannot name the ECS,
//! and only the command line names clap.

use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of the Rust files at `rel` (a file or a folder under src/), comments removed.
fn code(rel: &str) -> Vec<(PathBuf, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join(rel);
    let mut files = Vec::new();
    if root.is_dir() {
        sources(&root, &mut files);
    } else {
        files.push(root.with_extension("rs"));
    }
    assert!(!files.is_empty(), "no sources under src/{rel}");
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            let code: String = text
                .lines()
                .map(|l| l.split("//").next().unwrap_or(""))
                .collect::<Vec<_>>()
                .join("\n");
            (p, code)
        })
        .collect()
}

/// Paths of `layer` that name any of `forbidden` (as a word).
fn violations(layer: &str, forbidden: &[&str]) -> Vec<String> {
    let mut found = Vec::new();
    for (path, code) in code(layer) {
        for word in forbidden {
            let hit = code.match_indices(word).any(|(i, _)| {
                let before = code[..i].chars().next_back();
                let after = code[i + word.len()..].chars().next();
                let ident = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_');
                !ident(before) && !ident(after)
            });
            if hit {
                found.push(format!("{} names {word}", path.display()));
            }
        }
    }
    found
}

#[test]
fn the_renderer_cannot_name_the_ecs() {
    for layer in [
        "render", "accel", "geometry", "frame", "film", "shading", "sampling",
    ] {
        let v = violations(layer, &["hecs", "crate::ecs", "crate::scene"]);
        assert!(v.is_empty(), "{v:#?}");
    }
}

#[test]
fn dependencies_point_one_way() {
    let upper = ["cli", "watch", "pipeline", "job", "bench"];
    // Each layer, and the layers below the front end it must not name either.
    let lower: &[(&str, &[&str])] = &[
        ("scene", &[]),
        ("ecs", &["scene", "render"]),
        ("frame", &["scene", "ecs", "render"]),
        ("render", &["scene", "ecs"]),
        // The snapshot holds accel's structures: accel, the shapes and motion below it
        // never name the frame or the renderer.
        ("accel", &["scene", "ecs", "frame", "render"]),
        ("geometry", &["scene", "ecs", "frame", "render", "accel"]),
        ("motion", &["scene", "ecs", "frame", "render", "accel"]),
    ];
    let mut rules: Vec<(&str, Vec<String>)> = lower
        .iter()
        .map(|(layer, names)| {
            let modules = upper.iter().copied().chain(names.iter().copied());
            (*layer, modules.map(|m| format!("crate::{m}")).collect())
        })
        .collect();
    for layer in ["job", "pipeline"] {
        let modules = ["cli", "watch", "bench"];
        rules.push((layer, modules.map(|m| format!("crate::{m}")).to_vec()));
    }
    for (layer, forbidden) in &rules {
        let forbidden: Vec<&str> = forbidden.iter().map(String::as_str).collect();
        let v = violations(layer, &forbidden);
        assert!(v.is_empty(), "{v:#?}");
    }
}

#[test]
fn only_the_command_line_names_clap() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&root, &mut files);
    let mut v = Vec::new();
    for f in files {
        let rel = f
            .strip_prefix(&root)
            .unwrap()
            .to_string_lossy()
            .into_owned();
        if rel != "cli.rs" {
            v.extend(violations(rel.trim_end_matches(".rs"), &["clap"]));
        }
    }
    assert!(v.is_empty(), "{v:#?}");
}
