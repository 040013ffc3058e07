//! What a robot runs: rasterisers, fast CPU CNNs, post-processing and trackers.
//!
//! This crate sees only what a robot sees: [`scanbench_types::LaserScan`] and
//! [`scanbench_types::Odometry`]. It does not depend on the simulator and never reads ground
//! truth, so the same code runs on real recordings.

pub mod nn;
pub mod pallet;
pub mod petra;
