//! Sampling: the deterministic sampler keyed by (seed, frame, pixel, sample, dimension)
//! and warps from the unit square to other domains.

pub mod filter;
pub mod lanes;
pub mod sampler;
pub mod warp;

pub use sampler::{SampleSet, Sampler};
