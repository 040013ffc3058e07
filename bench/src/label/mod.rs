//! Labellers: the label map (same geometry as the PeTra rasteriser) a training pair needs for a
//! scan. They may read ground truth; the detectors never do.
//!
//! - [`exact_labels`]: the beams whose simulator hit is a person's leg.
//! - [`kio_labels`]: PeTra's KIO RTLS procedure on (noisy) tag positions, at most two tags:
//!   readings within 0.50 m of a tag, wall lines erased with a Hough transform, kept only with
//!   more than 5 label pixels.
//! - [`bootstrap_labels`]: PeTra's own procedure on a trained detector's people: readings
//!   within 0.15 m of each leg, or 0.30 m of the person where the legs are unknown; scans
//!   without people dropped.
//!
//! Every labeller places a reading on the pixel the rasteriser puts it on (measured range, the
//! configured beam geometry), so label and input pixels coincide.

mod bootstrap;
mod exact;
mod hough;
mod kio;

#[cfg(test)]
mod tests;

pub use bootstrap::{BootstrapConfig, bootstrap_labels};
pub use exact::exact_labels;
pub use hough::{HoughConfig, LineSegment, erase_lines};
pub use kio::{KioConfig, kio_labels};

use scanbench_detectors::petra::PetraError;

/// What can go wrong while labelling.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LabelError {
    /// The per-beam truth does not line up with the scan.
    #[error("scan at t = {stamp_s} s has {beams} beams but its truth has {truth}")]
    TruthLength {
        /// Scan stamp, seconds.
        stamp_s: f64,
        /// Beams in the scan.
        beams: usize,
        /// Entries in the truth.
        truth: usize,
    },
    /// More RTLS tags than the KIO procedure supports.
    #[error("KIO labelling takes at most {max} tags, got {got}")]
    TooManyTags {
        /// Supported.
        max: usize,
        /// Received.
        got: usize,
    },
    /// A tag or detection position that is not finite.
    #[error("{what} {index} has a non-finite position")]
    NonFinite {
        /// Tag, person or leg.
        what: &'static str,
        /// Its index.
        index: usize,
    },
    /// A radius or count that cannot be used.
    #[error("invalid labeller configuration: `{field}` {reason}")]
    InvalidConfig {
        /// Field.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// The map geometry or scan was rejected by the rasteriser.
    #[error(transparent)]
    Geometry(#[from] PetraError),
}

/// Result of a labeller.
pub type Result<T> = std::result::Result<T, LabelError>;

/// Marks, on a fresh map, the pixel of every beam whose laser-frame point satisfies `keep`.
fn label_beams(
    scan: &scanbench_types::LaserScan,
    geo: &scanbench_detectors::petra::OccupancyConfig,
    mut keep: impl FnMut(usize, scanbench_types::Point2) -> bool,
) -> Result<scanbench_detectors::petra::GridMap> {
    geo.validate()?;
    // Validates the scan's angles exactly as the rasteriser does.
    geo.rasterise(scan)?;
    let mut map = scanbench_detectors::petra::GridMap::zeros(geo.size_px);
    for i in 0..scan.ranges.len() {
        if let Some(p) = geo.beam_point(scan, i)
            && keep(i, p)
            && let Some((r, c)) = geo.point_to_pixel(p)
        {
            map.set(r, c, 1.0);
        }
    }
    Ok(map)
}

fn check_radius(field: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(LabelError::InvalidConfig { field, reason: format!("must be finite and > 0, got {v}") })
    }
}
