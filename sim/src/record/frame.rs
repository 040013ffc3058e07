//! One recorded frame, split into what the robot perceives and what only the simulator knows.

use crate::agents::{PalletTruth, PersonTruth, RtlsReading};
use scanbench_types::{LaserScan, Odometry, Pose2, ScanTruth};

/// What the robot itself measures: the only part a detector may see.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSide {
    /// The (noisy) scan.
    pub scan: LaserScan,
    /// The robot's (drifting) odometry.
    pub odometry: Odometry,
}

/// Exact ground truth of a frame (for labellers and scoring, never for detectors).
#[derive(Debug, Clone, PartialEq)]
pub struct TruthSide {
    /// True `base_link` pose.
    pub robot_pose_in_world: Pose2,
    /// True sensor pose.
    pub sensor_pose_in_world: Pose2,
    /// Exact per-beam ranges and hit labels of the scan.
    pub scan: ScanTruth,
    /// Every person, in id order.
    pub people: Vec<PersonTruth>,
    /// Every pallet, in id order.
    pub pallets: Vec<PalletTruth>,
}

/// One frame of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame number from 0.
    pub index: u32,
    /// Time, seconds from the start.
    pub stamp_s: f64,
    /// The robot's perception.
    pub robot: RobotSide,
    /// The simulator's truth.
    pub truth: TruthSide,
    /// RTLS (KIO) readings that arrived since the previous frame: an external sensor of the
    /// world used as a labeller, neither robot perception nor exact truth.
    pub rtls: Vec<RtlsReading>,
}
