//! Every file in scenes/ loads and renders, so the examples never drift from the format.

use kinescope::Job;

use crate::util::render_job;

#[test]
fn every_scene_file_loads_and_renders() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut count = 0;
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        if path.extension().is_none_or(|e| e != "ron") {
            continue;
        }
        let mut s = kinescope::load_file(&path).unwrap_or_else(|e| panic!("{e}"));
        let first = s.settings().frames.start;
        let (film, stats) = render_job(&mut s, &Job::new().size(40, 24).spp(1), first);
        assert_eq!(stats.non_finite, 0, "{}", path.display());
        let first_px = film.pixels[0];
        assert!(
            film.pixels.iter().any(|p| *p != first_px),
            "{} renders a flat image",
            path.display()
        );
        count += 1;
    }
    assert!(count >= 3, "expected the example scenes, found {count}");
}

#[test]
fn the_default_command_renders_the_shipped_showcase() {
    // What `kinescope` with no arguments renders, and under which name, against the file
    // shipped at that path today.
    let (text, path, out) = kinescope::cli::default_scene();
    assert_eq!(path, std::path::Path::new("scenes/showcase.ron"));
    assert_eq!(out, std::path::Path::new("out/showcase"));
    let file = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path))
        .unwrap();
    assert!(
        file == text,
        "the embedded scene differs from {}",
        path.display()
    );
}
