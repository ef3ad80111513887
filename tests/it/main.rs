//! The integration test binary (one link for all integration tests).

mod accel;
mod cli;
mod determinism;
mod distribution;
mod intersect;
mod render_props;
mod sampling;
mod scene_errors;
mod scenes;
mod util;
mod watch;
