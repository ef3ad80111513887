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
    let upper = [
        "crate::cli",
        "crate::watch",
        "crate::pipeline",
        "crate::job",
        "crate::bench",
    ];
    let rules: &[(&str, &[&str])] = &[
        ("scene", &upper),
        (
            "ecs",
            &[&upper[..], &["crate::scene", "crate::render"]].concat(),
        ),
        (
            "frame",
            &[&upper[..], &["crate::scene", "crate::ecs", "crate::render"]].concat(),
        ),
        (
            "render",
            &[&upper[..], &["crate::scene", "crate::ecs"]].concat(),
        ),
        // The snapshot holds accel's structures: accel, the shapes and motion below it
        // never name the frame or the renderer.
        (
            "accel",
            &[
                &upper[..],
                &[
                    "crate::scene",
                    "crate::ecs",
                    "crate::frame",
                    "crate::render",
                ],
            ]
            .concat(),
        ),
        (
            "geometry",
            &[
                &upper[..],
                &[
                    "crate::scene",
                    "crate::ecs",
                    "crate::frame",
                    "crate::render",
                    "crate::accel",
                ],
            ]
            .concat(),
        ),
        (
            "motion",
            &[
                &upper[..],
                &[
                    "crate::scene",
                    "crate::ecs",
                    "crate::frame",
                    "crate::render",
                    "crate::accel",
                ],
            ]
            .concat(),
        ),
        ("job", &["crate::cli", "crate::watch", "crate::bench"]),
        ("pipeline", &["crate::cli", "crate::watch", "crate::bench"]),
    ];
    for (layer, forbidden) in rules {
        let v = violations(layer, forbidden);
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
