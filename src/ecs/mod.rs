//! The ECS side: components, the per-frame systems, and the [`Stage`] that owns the World
//! and runs the systems in one visible order ([`Stage::run_frame`]). Systems are plain
//! functions over the `hecs::World`; per-frame inputs (the shutter interval) are explicit
//! arguments. The result is a [`FrameSnapshot`](crate::frame::FrameSnapshot): after
//! `run_frame` returns, nothing reads the World until the next frame.
//!
//! Depends on the frame and shape types below it, never on `scene` (which builds stages)
//! or on `render` (which reads snapshots).

pub mod animate;
pub mod bounds;
pub mod components;
pub mod extract;
pub mod stage;

pub use stage::{
    Capacity, EntitySpec, FrameTime, Stage, StageSetup, Summary, SystemError, SystemOrder,
    SystemTimings,
};

/// Entities per batch when a system runs in parallel: large enough that rayon's
/// dispatch is noise, small enough to balance two to a few dozen threads.
const BATCH: u32 = 8192;

/// Runs `f` on every item of `query`, in parallel over its batches when there are
/// several (on the current rayon pool); returns whether `f` returned true for any item.
/// For systems whose items are independent (the built-in `animate` and `bounds`, and a
/// user system such as `examples/particles.rs`): the result then does not depend on the
/// thread count.
pub fn par_batches<'q, Q: hecs::Query + 'q>(
    query: hecs::QueryMut<'q, Q>,
    f: impl Fn(Q::Item<'q>) -> bool + Sync,
) -> bool
where
    for<'a> Q::Item<'a>: Send,
{
    use rayon::prelude::*;
    let batches: Vec<_> = query.into_iter_batched(BATCH).collect();
    let run = |batch: hecs::Batch<'q, Q>| batch.fold(false, |any, item| f(item) | any);
    if batches.len() <= 1 {
        batches.into_iter().fold(false, |any, b| run(b) | any)
    } else {
        batches
            .into_par_iter()
            .map(run)
            .reduce(|| false, |a, b| a | b)
    }
}
