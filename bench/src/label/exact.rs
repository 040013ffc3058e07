//! Exact labels from the simulator's per-beam truth.

use super::{LabelError, Result, label_beams};
use scanbench_detectors::petra::{GridMap, OccupancyConfig};
use scanbench_types::{LaserScan, ScanTruth};

/// The label map of the beams whose truth hit is a person's leg, each on the pixel its
/// measured range puts it on. Errors when the truth does not have one entry per beam.
pub fn exact_labels(scan: &LaserScan, truth: &ScanTruth, geo: &OccupancyConfig) -> Result<GridMap> {
    if truth.beams.len() != scan.ranges.len() {
        return Err(LabelError::TruthLength {
            stamp_s: scan.stamp_s,
            beams: scan.ranges.len(),
            truth: truth.beams.len(),
        });
    }
    label_beams(scan, geo, |i, _| truth.beams[i].hit.is_leg())
}
