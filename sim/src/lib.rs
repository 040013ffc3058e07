//! The simulated world: scenes, agents and LIDAR sensors with exact per-beam ground truth.
//!
//! `sim` knows nothing of detectors. It produces [`scanbench_types::LaserScan`]s for robots and
//! [`scanbench_types::ScanTruth`] for labellers and scoring.

pub mod agents;
pub mod cast;
pub mod lidar;
pub mod plane;
pub mod record;
pub mod scenario;
pub mod scene;
pub mod world;
