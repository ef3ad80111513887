//! Every file in scenes/ loads and renders, so the examples never drift from the format.

use crate::util::render;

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
        s.settings.width = 40;
        s.settings.height = 24;
        s.settings.spp = 1;
        let first = s.settings.frames.start;
        let (film, stats) = render(&mut s, first);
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
fn the_embedded_showcase_is_the_shipped_file() {
    let file = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/showcase.ron"))
        .unwrap();
    assert_eq!(file, kinescope::scene::SHOWCASE);
}
