//! Same scene and seed, same bits: whatever the thread count or process split.

use crate::util::{render, render_threads, scene};

fn small_showcase() -> kinescope::Scene {
    let mut s = scene(kinescope::scene::SHOWCASE);
    s.settings.width = 64;
    s.settings.height = 36;
    s.settings.spp = 4;
    s
}

#[test]
fn one_and_two_threads_give_bit_identical_frames() {
    let (a, sa) = render_threads(&mut small_showcase(), 1, 1);
    let (b, sb) = render_threads(&mut small_showcase(), 1, 2);
    let (c, _) = render_threads(&mut small_showcase(), 1, 3);
    assert_eq!(a.to_srgb8(), b.to_srgb8());
    assert!(a == b && b == c, "linear films differ");
    assert_eq!(sa, sb, "ray counts differ");
}

#[test]
fn a_frame_alone_equals_the_same_frame_in_a_sequence() {
    let mut seq = small_showcase();
    let _ = render(&mut seq, 0);
    let _ = render(&mut seq, 1);
    let (in_sequence, _) = render(&mut seq, 2);
    let (alone, _) = render(&mut small_showcase(), 2);
    assert!(in_sequence == alone);
}

#[test]
fn the_seed_changes_the_noise_but_not_the_picture() {
    let mut a = small_showcase();
    let mut b = small_showcase();
    b.settings.seed += 1;
    let (fa, _) = render(&mut a, 0);
    let (fb, _) = render(&mut b, 0);
    assert!(fa != fb, "a different seed must give different samples");
    let mean = |f: &kinescope::film::Film| {
        f.pixels.iter().map(|p| p.x + p.y + p.z).sum::<f32>() / f.pixels.len() as f32
    };
    assert!((mean(&fa) - mean(&fb)).abs() < 0.01 * mean(&fa));
}

#[test]
fn a_cancelled_render_stops_and_says_so() {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let mut s = small_showcase();
    let (snap, _) = kinescope::ecs::run_frame(&mut s, 0);
    let cancel = AtomicBool::new(false);
    let done = AtomicUsize::new(0);
    let r = kinescope::render::render_frame(&snap, &cancel, &|| {
        if done.fetch_add(1, Ordering::Relaxed) == 1 {
            cancel.store(true, Ordering::Relaxed);
        }
    });
    assert!(matches!(r, Err(kinescope::Error::Cancelled)), "{r:?}");
    assert!(done.load(Ordering::Relaxed) < kinescope::render::tile_count(64, 36) as usize);
}
