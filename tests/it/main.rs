//! The integration test binary (one link for all integration tests).

mod accel;
mod assets;
mod browser;
mod cli;
mod degenerate;
mod deploy;
mod determinism;
mod distribution;
mod farm;
mod format_doc;
mod generators;
mod hierarchy;
mod hostile;
mod intersect;
mod keys;
mod layers;
mod output;
mod render_props;
mod sampling;
mod scene_errors;
mod scenes;
mod serve;
mod systems;
mod textures;
mod util;
mod watch;
