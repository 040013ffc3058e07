//! PeTra (Álvarez-Aparicio et al.): occupancy map → U-Net → leg blobs → leg pairing → people →
//! constant-velocity Kalman tracking; and a classical geometric leg detector to beat.
//!
//! Every quirk of the published original is an option, with the corrected behaviour the
//! default: [`PetraCompat`] (rasteriser), [`PostprocessConfig`] (threshold, centroids, pairing),
//! [`TrackerConfig`] (association). [`PetraConfig::original`] switches them all on.
//!
//! ```
//! use scanbench_detectors::petra::{
//!     GridMap, OccupancyConfig, PostprocessConfig, people_from_probabilities,
//! };
//! use scanbench_types::Point2;
//! // Two leg blobs 30 cm apart, 2 m ahead.
//! let geo = OccupancyConfig::petra();
//! let mut prob = GridMap::zeros(geo.size_px);
//! for y in [0.15, -0.15] {
//!     let (r, c) = geo.point_to_pixel(Point2::new(2.0, y)).unwrap();
//!     prob.set(r, c, 0.9);
//!     prob.set(r + 1, c, 0.9);
//! }
//! let frame = people_from_probabilities(&prob, &geo, &PostprocessConfig::corrected()).unwrap();
//! assert_eq!(frame.people.len(), 1);
//! assert!((frame.people[0].position.x - 2.02).abs() < 0.02);
//! ```

mod baseline;
mod contours;
mod detector;
mod error;
mod grid;
mod kalman;
mod pairing;
mod postprocess;
mod raster;
mod tracker;

#[cfg(test)]
mod tests;

pub use baseline::{BaselineConfig, GeometricLegDetector, Segment, SegmentFeatures};
pub use contours::{Contour, contour_moments, find_contours, opencv_centroid};
pub use detector::{
    LegProbabilityModel, NetworkModel, PetraConfig, PetraDetector, PetraOutput, sigmoid_map,
};
pub use error::{PetraError, Result};
pub use grid::GridMap;
pub use kalman::ConstantVelocityKf;
pub use pairing::{
    LegEstimate, PairingConfig, PeopleFrame, PersonEstimate, merge_close_legs, pair_legs,
};
pub use postprocess::{
    PostprocessConfig, ThresholdMode, blobs, calibrate_absolute_threshold, extract_legs, leg_mask,
    people_from_probabilities,
};
pub use raster::{OccupancyConfig, PetraCompat};
pub use tracker::{Association, Tracker, TrackerConfig};
