//! The watcher, run as a thread through the library API: edits re-render, broken edits
//! keep the last good frame, editor save styles are picked up, bursts collapse.
//! Deadlines are generous and states are polled, for loaded CI machines; negative checks
//! wait for an event that proves the watcher has handled everything before it (an error
//! report, or the "unchanged" report of an identical save), never for a fixed time.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use kinescope::Job;
use kinescope::pipeline::{Hooks, PngFolder, render_sequence};
use kinescope::watch::{WatchEvent, WatchOptions, run};

const DEADLINE: Duration = Duration::from_secs(60);

fn scene_text(color: &str, radius: &str) -> String {
    format!(
        r#"Scene(
    version: 1,
    render: (width: 48, height: 32, samples: 2),
    camera: (position: (0, 1, 4), look_at: (0, 0.5, 0)),
    materials: [(name: "paint", diffuse: Rgb({color}))],
    lights: [Point(position: (2, 4, 3), intensity: 60)],
    entities: [
        (name: "floor", shape: Plane()),
        (name: "ball", shape: Sphere(radius: {radius}), material: "paint", transform: (translate: (0, 0.5, 0))),
    ],
)
"#
    )
}

/// The watcher's reports, and a signal for each new one.
#[derive(Default)]
struct Events {
    list: Mutex<Vec<WatchEvent>>,
    arrived: Condvar,
}

struct Watcher {
    dir: tempfile::TempDir,
    events: Arc<Events>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Watcher {
    fn start(initial: &str, poll: bool) -> Watcher {
        Watcher::start_with(Some(initial), "scene.ron", poll, None)
    }

    /// Watches `scene` (relative to a fresh folder; written first if `initial` is given),
    /// with `hook` called before each load.
    fn start_with(
        initial: Option<&str>,
        scene: &str,
        poll: bool,
        hook: Option<fn(&str)>,
    ) -> Watcher {
        let dir = tempfile::tempdir().unwrap();
        if let Some(text) = initial {
            std::fs::write(dir.path().join(scene), text).unwrap();
        }
        let events = Arc::new(Events::default());
        let stop = Arc::new(AtomicBool::new(false));
        let opts = WatchOptions {
            scene: dir.path().join(scene),
            job: Job::new()
                .threads(std::num::NonZeroUsize::new(2).unwrap())
                .unwrap(),
            out_dir: dir.path().join("out"),
            poll,
            exit_after: None,
            limits: Default::default(),
            animation: None,
            load_hook: hook,
            live: None,
        };
        let (e, s) = (events.clone(), stop.clone());
        let thread = std::thread::spawn(move || {
            run(&opts, &s, &mut |ev| {
                e.list.lock().unwrap().push(ev.clone());
                e.arrived.notify_all();
            })
            .unwrap();
        });
        Watcher {
            dir,
            events,
            stop,
            thread: Some(thread),
        }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn frame(&self) -> Option<Vec<u8>> {
        std::fs::read(self.path("out/frame_0000.png")).ok()
    }

    fn finished(&self) -> usize {
        self.count(|e| matches!(e, WatchEvent::Finished { .. }))
    }

    fn started(&self) -> usize {
        self.count(|e| matches!(e, WatchEvent::Started { .. }))
    }

    fn errors(&self) -> Vec<String> {
        self.events
            .list
            .lock()
            .unwrap()
            .iter()
            .filter_map(|e| match e {
                WatchEvent::Failed { message } => Some(message.clone()),
                _ => None,
            })
            .collect()
    }

    fn count(&self, f: impl Fn(&WatchEvent) -> bool) -> usize {
        self.events
            .list
            .lock()
            .unwrap()
            .iter()
            .filter(|e| f(e))
            .count()
    }

    /// Waits until `f` holds, checking it again on each event the watcher reports (files
    /// are on disk before the event that reports them); panics after the deadline.
    fn wait(&self, what: &str, f: impl Fn(&Watcher) -> bool) {
        let deadline = Instant::now() + DEADLINE;
        loop {
            let seen = self.events.list.lock().unwrap().len();
            if f(self) {
                return;
            }
            let left = deadline.saturating_duration_since(Instant::now());
            let list = self.events.list.lock().unwrap();
            let (list, timeout) = self
                .events
                .arrived
                .wait_timeout_while(list, left, |l| l.len() == seen)
                .unwrap();
            assert!(
                !timeout.timed_out(),
                "timed out waiting for {what}; events: {:?}",
                *list
            );
        }
    }

    /// Waits until `n` renders have finished and no render is in flight.
    fn wait_idle(&self, n: usize) {
        self.wait(&format!("{n} finished renders"), |w| w.finished() >= n);
    }
}

impl Drop for Watcher {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn fresh_render(text: &str) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let mut s = kinescope::load_str(text, Path::new("scene.ron")).unwrap();
    let mut sink = PngFolder::new(dir.path());
    render_sequence(&mut s, &Job::new(), &mut sink, Hooks::default()).unwrap();
    std::fs::read(dir.path().join("frame_0000.png")).unwrap()
}

#[test]
fn edits_rerender_broken_edits_keep_the_last_frame_and_fixes_resume() {
    let w = Watcher::start(&scene_text("0.8, 0.1, 0.1", "0.5"), false);
    w.wait_idle(1);
    assert!(
        w.path("out/preview.png").exists(),
        "a preview is written first"
    );
    let first = w.frame().unwrap();
    assert_eq!(first, fresh_render(&scene_text("0.8, 0.1, 0.1", "0.5")));

    // In-place edit of a colour: the frame changes.
    std::fs::write(w.path("scene.ron"), scene_text("0.1, 0.1, 0.8", "0.5")).unwrap();
    w.wait_idle(2);
    let blue = w.frame().unwrap();
    assert_ne!(blue, first);
    assert_eq!(blue, fresh_render(&scene_text("0.1, 0.1, 0.8", "0.5")));

    // A broken save: the error names line and column; the frame stays byte-identical.
    let broken = scene_text("0.1, 0.1, 0.8", "0.5").replace("radius: 0.5", "radius: 0.5,,");
    std::fs::write(w.path("scene.ron"), &broken).unwrap();
    w.wait("the error", |w| !w.errors().is_empty());
    let err = &w.errors()[0];
    assert!(err.contains("scene.ron:9:"), "{err}");
    // The error is reported by the load, and a failed load starts nothing: from here on
    // nothing more happens for this save.
    assert_eq!(w.frame().unwrap(), blue, "last good frame untouched");
    assert_eq!((w.started(), w.finished()), (2, 2));

    // Fixing the file resumes rendering.
    std::fs::write(w.path("scene.ron"), scene_text("0.1, 0.8, 0.1", "0.5")).unwrap();
    w.wait_idle(3);
    assert_eq!(
        w.frame().unwrap(),
        fresh_render(&scene_text("0.1, 0.8, 0.1", "0.5"))
    );
}

#[test]
fn editor_style_saves_are_picked_up() {
    let w = Watcher::start(&scene_text("0.8, 0.1, 0.1", "0.5"), false);
    w.wait_idle(1);
    // vim / VS Code: write a temp file (and a swap file), then rename it over the scene.
    std::fs::write(w.path(".scene.ron.swp"), "junk").unwrap();
    std::fs::write(w.path("scene.ron.tmp"), scene_text("0.8, 0.8, 0.1", "0.5")).unwrap();
    std::fs::rename(w.path("scene.ron.tmp"), w.path("scene.ron")).unwrap();
    w.wait_idle(2);
    assert_eq!(
        w.frame().unwrap(),
        fresh_render(&scene_text("0.8, 0.8, 0.1", "0.5"))
    );
    // neovim: delete, then create anew.
    std::fs::remove_file(w.path("scene.ron")).unwrap();
    std::thread::sleep(Duration::from_millis(50));
    std::fs::write(w.path("scene.ron"), scene_text("0.8, 0.8, 0.1", "0.3")).unwrap();
    w.wait_idle(3);
    assert_eq!(
        w.frame().unwrap(),
        fresh_render(&scene_text("0.8, 0.8, 0.1", "0.3"))
    );
    // Truncate, then write.
    let f = std::fs::OpenOptions::new()
        .write(true)
        .truncate(true)
        .open(w.path("scene.ron"))
        .unwrap();
    drop(f);
    std::fs::write(w.path("scene.ron"), scene_text("0.2, 0.8, 0.8", "0.3")).unwrap();
    w.wait_idle(4);
    assert_eq!(
        w.frame().unwrap(),
        fresh_render(&scene_text("0.2, 0.8, 0.8", "0.3"))
    );
    // Touching the file without changing it renders nothing new.
    std::fs::write(w.path("scene.ron"), scene_text("0.2, 0.8, 0.8", "0.3")).unwrap();
    w.wait("the unchanged report", |w| {
        w.count(|e| *e == WatchEvent::Unchanged) > 0
    });
    assert_eq!(w.started(), 4);
    assert!(w.errors().is_empty(), "{:?}", w.errors());
}

#[test]
fn a_burst_of_edits_renders_only_the_last_state() {
    let w = Watcher::start(&scene_text("0.8, 0.1, 0.1", "0.5"), false);
    w.wait_idle(1);
    let last = scene_text("0.9, 0.5, 0.5", "0.5");
    let expected = fresh_render(&last);
    // Ten saves well inside one debounce window (30 ms).
    for i in 0..10 {
        let c = format!("0.{i}, 0.5, 0.5");
        std::fs::write(w.path("scene.ron"), scene_text(&c, "0.5")).unwrap();
    }
    w.wait_idle(2);
    // An identical save: its "unchanged" report comes after every event of the burst
    // has been handled, so the counts below are final.
    let unchanged = |w: &Watcher| w.count(|e| *e == WatchEvent::Unchanged);
    let before = unchanged(&w);
    std::fs::write(w.path("scene.ron"), &last).unwrap();
    w.wait("the unchanged report", |w| unchanged(w) > before);
    assert_eq!(w.frame().unwrap(), expected);
    assert_eq!(
        (w.started(), w.finished()),
        (2, 2),
        "one render for the burst: {:?}",
        w.events.list.lock().unwrap()
    );
}

#[test]
fn a_failed_first_load_still_watches_and_polling_works() {
    let w = Watcher::start("Scene(version: 1, render: (width: 0))", true);
    w.wait("the first error", |w| !w.errors().is_empty());
    assert!(w.errors()[0].contains("width"), "{:?}", w.errors());
    assert!(w.frame().is_none());
    std::fs::write(w.path("scene.ron"), scene_text("0.5, 0.5, 0.5", "0.5")).unwrap();
    w.wait_idle(1);
    assert_eq!(
        w.frame().unwrap(),
        fresh_render(&scene_text("0.5, 0.5, 0.5", "0.5"))
    );
}

#[test]
fn a_missing_referenced_image_appearing_and_changing_rerenders() {
    let text = scene_text("0.8, 0.1, 0.1", "0.5").replace(
        r#"diffuse: Rgb(0.8, 0.1, 0.1)"#,
        r#"diffuse: Image(path: "tex.png")"#,
    );
    let save_image = |w: &Watcher, rgb: [u8; 3]| {
        image::RgbImage::from_pixel(4, 4, image::Rgb(rgb))
            .save(w.path("tex.tmp.png"))
            .unwrap();
        std::fs::rename(w.path("tex.tmp.png"), w.path("tex.png")).unwrap();
    };
    // The first load fails: the image does not exist yet. The error names it.
    let w = Watcher::start(&text, false);
    w.wait("the missing-file error", |w| !w.errors().is_empty());
    assert!(w.errors()[0].contains("tex.png"), "{:?}", w.errors());
    // The image appearing is noticed without touching the scene.
    save_image(&w, [200, 30, 30]);
    w.wait_idle(1);
    let red = w.frame().unwrap();
    // Editing the image re-renders (its decoded copy is not reused).
    save_image(&w, [30, 30, 200]);
    w.wait("a re-render after the image changed", |w| {
        w.frame().is_some_and(|f| f != red)
    });
}

#[test]
fn a_panicking_reload_is_reported_like_a_broken_save_and_watching_goes_on() {
    fn hook(text: &str) {
        if text.contains("INJECTED PANIC") {
            panic!("injected loader bug");
        }
    }
    let w = Watcher::start_with(
        Some(&scene_text("0.8, 0.1, 0.1", "0.5")),
        "scene.ron",
        false,
        Some(hook),
    );
    w.wait_idle(1);
    let good = w.frame().unwrap();
    let broken = format!("// INJECTED PANIC\n{}", scene_text("0.1, 0.8, 0.1", "0.5"));
    std::fs::write(w.path("scene.ron"), broken).unwrap();
    w.wait("the panic reported", |w| {
        w.errors().iter().any(|e| {
            e.contains("internal error: while loading") && e.contains("injected loader bug")
        })
    });
    assert_eq!(w.frame().unwrap(), good, "the last good frame is kept");
    // Fixed: the next save renders.
    let fixed = scene_text("0.1, 0.1, 0.8", "0.5");
    std::fs::write(w.path("scene.ron"), &fixed).unwrap();
    w.wait_idle(2);
    assert_eq!(w.frame().unwrap(), fresh_render(&fixed));
}

#[test]
fn a_scene_whose_folder_appears_after_start_is_picked_up() {
    let w = Watcher::start_with(None, "later/scene.ron", false, None);
    // Reported as a wait, not as an error.
    let folder = w.path("later");
    w.wait("the missing folder reported", |w| {
        w.count(|e| {
            *e == WatchEvent::Waiting {
                folder: folder.clone(),
            }
        }) > 0
    });
    let line = WatchEvent::Waiting {
        folder: folder.clone(),
    }
    .line();
    assert_eq!(
        line,
        format!(
            "{}: no such folder yet; waiting for it to appear",
            folder.display()
        )
    );
    // Nor is the scene file it cannot read there (the first load gives up on it after
    // half a second of retries).
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(w.errors().is_empty(), "{:?}", w.errors());
    std::fs::create_dir(w.path("later")).unwrap();
    let text = scene_text("0.8, 0.8, 0.1", "0.5");
    std::fs::write(w.path("later/scene.ron"), &text).unwrap();
    w.wait_idle(1);
    assert_eq!(w.frame().unwrap(), fresh_render(&text));
    // And edits in it are seen from then on.
    let text = scene_text("0.1, 0.8, 0.8", "0.5");
    std::fs::write(w.path("later/scene.ron"), &text).unwrap();
    w.wait_idle(2);
    assert_eq!(w.frame().unwrap(), fresh_render(&text));
    // The folder removed (its watch goes with it) and made again, as a checkout or a
    // sync tool does: the watcher is not deaf to it.
    std::fs::remove_dir_all(w.path("later")).unwrap();
    w.wait("the removal reported as a wait", |w| {
        w.count(|e| {
            *e == WatchEvent::Waiting {
                folder: folder.clone(),
            }
        }) == 2
    });
    assert!(w.errors().is_empty(), "{:?}", w.errors());
    std::fs::create_dir(w.path("later")).unwrap();
    let text = scene_text("0.8, 0.1, 0.8", "0.5");
    std::fs::write(w.path("later/scene.ron"), &text).unwrap();
    w.wait_idle(3);
    assert_eq!(w.frame().unwrap(), fresh_render(&text));
}

static STUCK: AtomicBool = AtomicBool::new(false);

#[test]
fn stop_returns_promptly_while_a_load_is_stuck() {
    fn hook(text: &str) {
        if text.contains("STUCK") {
            STUCK.store(true, Ordering::SeqCst);
            std::thread::sleep(Duration::from_secs(20));
        }
    }
    let text = format!("// STUCK\n{}", scene_text("0.8, 0.1, 0.1", "0.5"));
    let mut w = Watcher::start_with(Some(&text), "scene.ron", false, Some(hook));
    let start = Instant::now();
    while !STUCK.load(Ordering::SeqCst) {
        assert!(start.elapsed() < DEADLINE, "the load never started");
        std::thread::sleep(Duration::from_millis(5));
    }
    let asked = Instant::now();
    w.stop.store(true, Ordering::Relaxed);
    w.thread.take().unwrap().join().unwrap();
    let took = asked.elapsed();
    // Ctrl-C's budget is 200 ms; the margin is for a loaded CI machine.
    assert!(took < Duration::from_millis(400), "stop took {took:?}");
}

static EDITED: AtomicBool = AtomicBool::new(false);

#[test]
fn an_edit_during_a_slow_render_never_blocks_the_watcher() {
    // Found in review: replacing a render joined its thread, which finishes its tile
    // first, so an edit during a slow tile left the watcher deaf to Ctrl-C.
    fn hook(text: &str) {
        if text.contains("EDITED") {
            EDITED.store(true, Ordering::SeqCst);
        }
    }
    // Tiles of 16 x 16 pixels at 65,536 samples each take many seconds.
    let slow = scene_text("0.8, 0.1, 0.1", "0.5").replace("samples: 2", "samples: 65536");
    let mut w = Watcher::start_with(Some(&slow), "scene.ron", false, Some(hook));
    w.wait("the slow render started", |w| w.started() >= 1);
    std::fs::write(w.path("scene.ron"), format!("// EDITED\n{slow}")).unwrap();
    let start = Instant::now();
    while !EDITED.load(Ordering::SeqCst) {
        assert!(start.elapsed() < DEADLINE, "the edit was never loaded");
        std::thread::sleep(Duration::from_millis(5));
    }
    // Let the load end and the watcher handle it (queue the new scene, cancel the old).
    std::thread::sleep(Duration::from_millis(300));
    let asked = Instant::now();
    w.stop.store(true, Ordering::Relaxed);
    w.thread.take().unwrap().join().unwrap();
    let took = asked.elapsed();
    assert!(took < Duration::from_millis(400), "stop took {took:?}");
}

#[test]
fn a_gltf_file_is_watched_and_rerendered_when_it_changes() {
    // A glowing square in front of the default camera, in the colour given.
    let file = |rgb: [f32; 3]| {
        let mut g = crate::gltf::Gltf::new();
        g.push("materials", serde_json::json!({"emissiveFactor": rgb}));
        let mesh = g.mesh(true, Some(0));
        g.node(serde_json::json!({"mesh": mesh}), true);
        g.text()
    };
    // The first version is there before the watcher starts (written after, the watcher
    // may look first and report it missing).
    let w = Watcher::start_with(Some(&file([1.0, 0.2, 0.1])), "shot.gltf", true, None);
    let save = |text: String| {
        std::fs::write(w.path("shot.gltf.tmp"), text).unwrap();
        std::fs::rename(w.path("shot.gltf.tmp"), w.path("shot.gltf")).unwrap();
    };
    w.wait_idle(1);
    let first = w.frame().expect("frame 0 written");
    save(file([0.1, 0.2, 1.0]));
    w.wait_idle(2);
    assert_ne!(w.frame().unwrap(), first, "the edited file's frame");
    assert!(w.errors().is_empty(), "{:?}", w.errors());
}
