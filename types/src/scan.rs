//! `sensor_msgs/LaserScan` and the simulator's per-beam ground truth.

use crate::geom::{Point2, Pose2, Twist2};
use serde::{Deserialize, Serialize};

/// One planar scan, field for field a ROS `sensor_msgs/LaserScan` (plus the header's stamp and
/// frame). Beam `i` points at `angle_min + i * angle_increment` in the laser frame (REP-103).
/// Ranges follow REP-117: `+inf` no return, `-inf` closer than `range_min`, `NaN` invalid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    /// Acquisition time of the first beam, seconds since the start of the recording.
    pub stamp_s: f64,
    /// Frame the scan is expressed in (`laser`).
    pub frame_id: String,
    /// Angle of the first beam, radians.
    pub angle_min: f32,
    /// Angle of the last beam, radians.
    pub angle_max: f32,
    /// Angular step between beams, radians.
    pub angle_increment: f32,
    /// Time between beams, seconds.
    pub time_increment: f32,
    /// Time between scans, seconds.
    pub scan_time: f32,
    /// Minimum valid range, metres.
    pub range_min: f32,
    /// Maximum valid range, metres.
    pub range_max: f32,
    /// Measured ranges, metres (REP-117 special values).
    pub ranges: Vec<f32>,
    /// Intensities (unitless; empty when the sensor gives none).
    pub intensities: Vec<f32>,
}

impl LaserScan {
    /// Number of beams.
    pub fn len(&self) -> usize {
        self.ranges.len()
    }
    /// No beams.
    pub fn is_empty(&self) -> bool {
        self.ranges.is_empty()
    }
    /// Angle of beam `i`, radians, in the laser frame (computed in f64).
    pub fn beam_angle(&self, i: usize) -> f64 {
        self.angle_min as f64 + self.angle_increment as f64 * i as f64
    }
    /// The valid returns as points in the laser frame: `(beam index, point)` for every range
    /// that is finite and within `[range_min, range_max]`.
    pub fn points(&self) -> impl Iterator<Item = (usize, Point2)> + '_ {
        self.ranges
            .iter()
            .enumerate()
            .filter(|&(_, &r)| r.is_finite() && r >= self.range_min && r <= self.range_max)
            .map(|(i, &r)| {
                let a = self.beam_angle(i);
                (i, Point2::new(r as f64 * a.cos(), r as f64 * a.sin()))
            })
    }
}

/// What a beam hit, from the simulator's exact geometry. Ids are the scenario's ids.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum HitKind {
    /// No return within range.
    Nothing,
    /// A wall of the building.
    Wall,
    /// Static furniture (table and chair legs, sofa, bed, units, desks).
    Furniture,
    /// A person's left leg.
    LeftLeg {
        /// Person id.
        person: u32,
    },
    /// A person's right leg.
    RightLeg {
        /// Person id.
        person: u32,
    },
    /// A Euro pallet (or its load).
    Pallet {
        /// Pallet id.
        pallet: u32,
    },
    /// Any other object (another robot, a partition, a movable box).
    Object {
        /// Object id.
        object: u32,
    },
}

impl HitKind {
    /// The person whose leg this is, if any.
    pub fn person(&self) -> Option<u32> {
        match *self {
            HitKind::LeftLeg { person } | HitKind::RightLeg { person } => Some(person),
            _ => None,
        }
    }
    /// Whether this is a person's leg.
    pub fn is_leg(&self) -> bool {
        self.person().is_some()
    }
}

/// Exact, noise-free truth for one beam.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BeamTruth {
    /// Exact range to the first surface hit, metres; `+inf` when nothing is within range.
    pub range_m: f32,
    /// What that surface belongs to.
    pub hit: HitKind,
}

/// Per-beam ground truth of a scan, index-aligned with [`LaserScan::ranges`]. Only labellers and
/// scoring may read it; detectors never see it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ScanTruth {
    /// One entry per beam.
    pub beams: Vec<BeamTruth>,
}

impl ScanTruth {
    /// Indices of the beams that hit a leg of `person`.
    pub fn beams_on_person(&self, person: u32) -> impl Iterator<Item = usize> + '_ {
        self.beams
            .iter()
            .enumerate()
            .filter(move |(_, b)| b.hit.person() == Some(person))
            .map(|(i, _)| i)
    }
}

/// Odometry as a robot reports it (`nav_msgs/Odometry` in the plane): the base pose in the `odom`
/// frame, which drifts from the true pose in the world.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    /// Time, seconds.
    pub stamp_s: f64,
    /// `base_link` in `odom`.
    pub pose: Pose2,
    /// Velocity in `base_link`.
    pub twist: Twist2,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_skip_rep117_specials_and_out_of_range() {
        let scan = LaserScan {
            stamp_s: 0.0,
            frame_id: "laser".into(),
            angle_min: 0.0,
            angle_max: std::f32::consts::FRAC_PI_2 * 3.0,
            angle_increment: std::f32::consts::FRAC_PI_2,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.02,
            range_max: 5.6,
            ranges: vec![1.0, f32::INFINITY, f32::NAN, 0.01, 2.0],
            intensities: vec![],
        };
        let pts: Vec<_> = scan.points().collect();
        assert_eq!(pts.len(), 2);
        assert_eq!(pts[0].0, 0);
        assert!((pts[0].1.x - 1.0).abs() < 1e-9);
        assert_eq!(pts[1].0, 4);
        assert!((pts[1].1.x - 2.0).abs() < 1e-6 && pts[1].1.y.abs() < 1e-6);
    }

    #[test]
    fn hit_kind_person() {
        assert_eq!(HitKind::LeftLeg { person: 3 }.person(), Some(3));
        assert!(!HitKind::Wall.is_leg());
    }
}
