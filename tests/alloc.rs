//! No allocation per ray: a counting global allocator shows that rendering the same
//! frame with 16 times more samples (16 times more rays) allocates exactly as often.
//! (A test binary of its own, so no other test allocates concurrently.)

use std::alloc::{GlobalAlloc, Layout, System};
use std::num::NonZeroUsize;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use kinescope::Job;
use kinescope::pipeline::{Discard, Hooks, render_sequence};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations and rays of the whole frame loop (systems, render, a discarding sink) for
/// frame 1 of the showcase at 64x32 and `spp` samples, on one thread.
/// `one_thread` is shared by both measurements: a pool's threads end asynchronously
/// after it is dropped, and must not allocate inside the other measurement.
fn allocations_for(spp: u32, one_thread: &Job) -> (u64, u64) {
    let mut stage =
        kinescope::load_str(kinescope::scene::SHOWCASE, Path::new("showcase.ron")).unwrap();
    let job = one_thread.clone().size(64, 32).spp(spp).frame(1).unwrap();
    let mut run = || render_sequence(&mut stage, &job, &mut Discard, Hooks::default()).unwrap();
    // Warm the pool up so its own start-up allocations are not counted.
    run();
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let rays = run()[0].stats.total();
    (ALLOCATIONS.load(Ordering::Relaxed) - before, rays)
}

#[test]
fn rendering_allocates_per_tile_not_per_ray() {
    let one_thread = Job::new().threads(NonZeroUsize::MIN).unwrap();
    let (a1, rays1) = allocations_for(1, &one_thread);
    let (a16, rays16) = allocations_for(16, &one_thread);
    assert!(rays16 > 10 * rays1, "{rays1} vs {rays16} rays");
    assert_eq!(
        a1, a16,
        "allocations must not grow with the number of rays ({rays1} -> {rays16} rays)"
    );
    // A handful per tile (pixels, scratch) and per frame (the snapshot and its BVH):
    // far fewer than pixels.
    assert!(
        a16 < 64 * 32 / 4,
        "{a16} allocations for 8 tiles and one snapshot"
    );
}
