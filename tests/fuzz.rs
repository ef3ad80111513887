//! Mutation fuzzing of the three loaders that read user files: the RON scene loader, the
//! OBJ loader and the image loader. Seeds are the shipped scenes and assets (and a few
//! small made-up files); proptest applies random edits (bit flips, inserted and deleted
//! bytes, copied spans, numbers replaced by hostile values, deep nesting) and checks that
//! loading returns (an error or a value, never a panic), and that a scene which loads
//! also renders a tiny frame.
//!
//! CI runs a short pass with a fixed seed (`FUZZ_CASES`, default 64 per loader). A
//! longer run, with another seed each time:
//!
//! ```text
//! FUZZ_CASES=20000 FUZZ_SEED=$RANDOM cargo test --test fuzz
//! ```
//!
//! `FUZZ_VERBOSE=1` (with `-- --nocapture`) prints what each mutated scene did. A
//! failure prints the smallest edit list proptest found; the cases found so far are
//! kept as tests of their own (tests/it/hostile.rs).

use std::path::{Path, PathBuf};

use kinescope::Job;
use kinescope::pipeline::render_film;
use kinescope::scene::{Loader, ResourceLimits};
use kinescope::shading::image::Image;
use proptest::prelude::*;

/// Numbers a careless or hostile user types.
const HOSTILE: &[&str] = &[
    "1e38",
    "-3e38",
    "3.4e38",
    "1e39",
    "18446744073709551615",
    "NaN",
    "inf",
    "-inf",
    "0",
    "-0",
    "1e-45",
    "4294967295",
    "-1",
    "1e6",
    "1000001",
    "65536",
    "16384",
    "1e29",
    "0.5",
    "-1e6",
];

/// One random edit; positions are taken modulo the input's length.
#[derive(Clone, Debug)]
enum Edit {
    Flip { at: usize, bit: u8 },
    Insert { at: usize, byte: u8 },
    Delete { at: usize, len: usize },
    Copy { from: usize, len: usize, to: usize },
    Number { nth: usize, value: usize },
    Nest { at: usize, depth: usize },
    Truncate { at: usize },
}

fn edit() -> impl Strategy<Value = Edit> {
    // Mostly number swaps, which keep the syntax valid and so reach the validation and
    // the stages after it; the byte-level edits exercise the parsers.
    prop_oneof![
        2 => (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Edit::Flip { at, bit }),
        1 => (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Edit::Insert { at, byte }),
        1 => (any::<usize>(), 1usize..64).prop_map(|(at, len)| Edit::Delete { at, len }),
        1 => (any::<usize>(), 1usize..256, any::<usize>())
            .prop_map(|(from, len, to)| Edit::Copy { from, len, to }),
        12 => (any::<usize>(), 0..HOSTILE.len()).prop_map(|(nth, value)| Edit::Number { nth, value }),
        1 => (any::<usize>(), 1usize..2000).prop_map(|(at, depth)| Edit::Nest { at, depth }),
        1 => any::<usize>().prop_map(|at| Edit::Truncate { at }),
    ]
}

/// Spans of ASCII number-like tokens in `b`.
fn numbers(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts =
            b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && (i == 0 || !b[i - 1].is_ascii_alphanumeric()) {
            let s = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'.' || b[i] == b'-') {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

fn apply(seed: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for e in edits {
        let n = b.len().max(1);
        match *e {
            Edit::Flip { at, bit } => {
                if !b.is_empty() {
                    b[at % n] ^= 1 << bit;
                }
            }
            Edit::Insert { at, byte } => b.insert(at % (b.len() + 1), byte),
            Edit::Delete { at, len } => {
                let s = at % n;
                let e = (s + len).min(b.len());
                b.drain(s.min(e)..e);
            }
            Edit::Copy { from, len, to } => {
                let s = from % n;
                let span: Vec<u8> = b[s.min(b.len())..(s + len).min(b.len())].to_vec();
                let at = to % (b.len() + 1);
                b.splice(at..at, span);
            }
            Edit::Number { nth, value } => {
                let spans = numbers(&b);
                if !spans.is_empty() {
                    let (s, e) = spans[nth % spans.len()];
                    b.splice(s..e, HOSTILE[value].bytes());
                }
            }
            Edit::Nest { at, depth } => {
                let at = at % (b.len() + 1);
                let open = vec![b'('; depth];
                b.splice(at..at, open);
            }
            Edit::Truncate { at } => b.truncate(at % (b.len() + 1)),
        }
    }
    b
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Files under `dir` with one of `exts`.
fn files(dir: &Path, exts: &[&str]) -> Vec<(PathBuf, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| exts.iter().any(|e| x == *e)))
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    v.sort();
    v
}

fn config() -> ProptestConfig {
    let cases = std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(64);
    // A fixed seed in CI (the same cases every run); `FUZZ_SEED` explores others.
    let seed = std::env::var("FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed),
        // Failures are reported in the output (with the smallest edit list found), not
        // written into the source tree.
        failure_persistence: None,
        // Shrinking re-runs the loader many times: keep it bounded.
        max_shrink_iters: 256,
        ..ProptestConfig::default()
    }
}

/// Small limits, so a mutated scene cannot ask for much.
fn limits() -> ResourceLimits {
    ResourceLimits {
        file_bytes: 8 << 20,
        texels: 1 << 20,
        film_bytes: None,
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn scene_loader_never_panics(pick in any::<usize>(), edits in prop::collection::vec(edit(), 1..8)) {
        let seeds = files(&root().join("scenes"), &["ron"]);
        let (path, seed) = &seeds[pick % seeds.len()];
        let bytes = apply(seed, &edits);
        // Loads from the seed's path, so its meshes and images resolve (and get mutated
        // neighbours' treatment through the OBJ and image targets below).
        let Ok(text) = std::str::from_utf8(&bytes) else {
            return Ok(());
        };
        let mut loader = Loader::with_limits(limits());
        let loaded = loader.load_str(text, path);
        if std::env::var_os("FUZZ_VERBOSE").is_some() {
            match &loaded {
                Ok(_) => eprintln!("{}: loads", path.display()),
                Err(e) => eprintln!("{}", kinescope::error::clip(&e.to_string(), 160)),
            }
        }
        if let Ok(mut stage) = loaded {
            let s = stage.settings().clone();
            if stage.check_frames(s.frames.clone(), s.fps, 4).is_ok() {
                let job = Job::new().size(8, 6).spp(1);
                let _ = render_film(&mut stage, &job, s.frames.start);
            }
        }
    }

    #[test]
    fn obj_loader_never_panics(pick in any::<usize>(), edits in prop::collection::vec(edit(), 1..8)) {
        let mut seeds = files(&root().join("scenes/assets"), &["obj"]);
        seeds.push((
            PathBuf::from("quad.obj"),
            b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\nf -4 -3 -2\n".to_vec(),
        ));
        let (path, seed) = &seeds[pick % seeds.len()];
        let bytes = apply(seed, &edits);
        let _ = kinescope::scene::obj::parse(path, &String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn image_loader_never_panics(pick in any::<usize>(), srgb in any::<bool>(), edits in prop::collection::vec(edit(), 1..6)) {
        let mut seeds = files(&root().join("scenes/assets"), &["png"]);
        // A JPEG and a 16-bit PNG, made here (the shipped assets are 8-bit PNGs).
        let img = image::RgbImage::from_fn(8, 8, |x, y| image::Rgb([x as u8 * 30, y as u8 * 30, 99]));
        let mut jpeg = Vec::new();
        image::DynamicImage::ImageRgb8(img.clone())
            .write_to(&mut std::io::Cursor::new(&mut jpeg), image::ImageFormat::Jpeg)
            .unwrap();
        seeds.push((PathBuf::from("made.jpg"), jpeg));
        let mut png16 = Vec::new();
        image::DynamicImage::ImageRgb16(image::DynamicImage::ImageRgb8(img).to_rgb16())
            .write_to(&mut std::io::Cursor::new(&mut png16), image::ImageFormat::Png)
            .unwrap();
        seeds.push((PathBuf::from("made16.png"), png16));
        let (path, seed) = &seeds[pick % seeds.len()];
        let bytes = apply(seed, &edits);
        let _ = Image::decode(path, &bytes, srgb, 1 << 20);
    }
}
