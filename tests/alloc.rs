//! No allocation per ray: a counting global allocator shows that rendering the same
//! frame with 16 times more samples (16 times more rays) allocates exactly as often.
//! (A test binary of its own, so no other test allocates concurrently.)

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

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

fn allocations_for(spp: u32) -> (u64, u64) {
    let mut s = kinescope::load_str(kinescope::scene::SHOWCASE, Path::new("showcase.ron")).unwrap();
    s.settings.width = 64;
    s.settings.height = 32;
    s.settings.spp = spp;
    let (snap, _) = kinescope::ecs::run_frame(&mut s, 1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let cancel = AtomicBool::new(false);
    // Warm the pool up so its own start-up allocations are not counted.
    pool.install(|| kinescope::render::render_frame(&snap, &cancel, &|| {}).unwrap());
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let rays = pool.install(|| {
        kinescope::render::render_frame(&snap, &cancel, &|| {})
            .unwrap()
            .stats
            .total()
    });
    (ALLOCATIONS.load(Ordering::Relaxed) - before, rays)
}

#[test]
fn rendering_allocates_per_tile_not_per_ray() {
    let (a1, rays1) = allocations_for(1);
    let (a16, rays16) = allocations_for(16);
    assert!(rays16 > 10 * rays1, "{rays1} vs {rays16} rays");
    assert_eq!(
        a1, a16,
        "allocations must not grow with the number of rays ({rays1} -> {rays16} rays)"
    );
    // A handful per tile (pixels, scratch) and per frame: far fewer than pixels.
    assert!(a16 < 64 * 32 / 4, "{a16} allocations for 8 tiles");
}
