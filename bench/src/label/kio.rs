//! PeTra's KIO RTLS labelling (`data_labeling_one_person`): readings within 0.50 m of a tag
//! become label pixels, wall lines are erased, and the sample is kept only if more than 5
//! label pixels remain. KIO has two tags, so at most two people are ever labelled.

use super::hough::{HoughConfig, erase_lines};
use super::{LabelError, Result, check_radius, label_beams};
use scanbench_detectors::petra::{GridMap, OccupancyConfig};
use scanbench_types::{LaserScan, Point2};

/// KIO labelling parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KioConfig {
    /// Readings closer than this to a tag are labelled, metres (PeTra: 0.50).
    pub radius_m: f64,
    /// Most tags accepted (KIO: 2).
    pub max_tags: usize,
    /// A sample needs more than this many label pixels after line erasure (PeTra: 5).
    pub min_label_px: usize,
    /// Erase wall lines (PeTra does).
    pub erase_lines: bool,
    /// Line detection and erasure.
    pub hough: HoughConfig,
}

impl Default for KioConfig {
    fn default() -> Self {
        Self {
            radius_m: 0.50,
            max_tags: 2,
            min_label_px: 5,
            erase_lines: true,
            hough: HoughConfig::default(),
        }
    }
}

/// The KIO label map of a scan given the tags' (noisy) positions in the laser frame, or `None`
/// when too few label pixels remain.
pub fn kio_labels(
    scan: &LaserScan,
    tags_in_laser: &[Point2],
    geo: &OccupancyConfig,
    cfg: &KioConfig,
) -> Result<Option<GridMap>> {
    check_radius("radius_m", cfg.radius_m)?;
    if tags_in_laser.len() > cfg.max_tags {
        return Err(LabelError::TooManyTags { max: cfg.max_tags, got: tags_in_laser.len() });
    }
    if let Some(index) = tags_in_laser.iter().position(|t| !t.is_finite()) {
        return Err(LabelError::NonFinite { what: "tag", index });
    }
    let mut map =
        label_beams(scan, geo, |_, p| tags_in_laser.iter().any(|t| p.dist(*t) < cfg.radius_m))?;
    if cfg.erase_lines {
        erase_lines(&mut map, &cfg.hough);
    }
    Ok((map.count_nonzero() > cfg.min_label_px).then_some(map))
}
