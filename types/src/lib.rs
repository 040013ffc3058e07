//! Value types shared by every part of scanbench, with no dependency but `serde`.
//!
//! The folders show the one-way dependencies: `sim` (the world) and `detectors` (what a robot
//! runs) both depend on this crate and never on each other; `bench` ties them together. A
//! detector receives a [`LaserScan`] and an [`Odometry`]; the per-beam [`BeamTruth`] and the
//! agents' exact states stay on the simulator's and the scorer's side of the line.
//!
//! Conventions: REP-103 frames (x forward, y left, angles counter-clockwise, radians), REP-117
//! range values (`+inf` no return, `-inf` too close, `NaN` invalid), SI units in field names.
//!
//! ```
//! use scanbench_types::{Point2, Pose2};
//! let robot_in_world = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
//! let p_in_world = robot_in_world.transform_point(Point2::new(1.0, 0.0));
//! assert!((p_in_world.x - 1.0).abs() < 1e-12 && (p_in_world.y - 3.0).abs() < 1e-12);
//! ```

pub mod assign;
mod geom;
mod scan;
mod track;

pub use geom::{Point2, Pose2, Twist2, wrap_angle};
pub use scan::{BeamTruth, HitKind, LaserScan, Odometry, ScanTruth};
pub use track::{Detection, Track};
