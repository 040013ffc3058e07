//! PeTra's bootstrapped labels (`data_labeling_with_petra`): a trained detector's people label
//! the readings around them — 15 cm discs around each leg, or a 30 cm disc around the person
//! where the legs are unknown; scans in which the detector found nobody are dropped.

use super::hough::{HoughConfig, erase_lines};
use super::{LabelError, Result, check_radius, label_beams};
use scanbench_detectors::petra::{GridMap, OccupancyConfig, PersonEstimate};
use scanbench_types::LaserScan;

/// Bootstrap labelling parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BootstrapConfig {
    /// Radius around each detected leg, metres (paper: 0.15).
    pub leg_radius_m: f64,
    /// Radius around a person whose legs are unknown, metres (PeTra's labeller: 0.30).
    pub centre_radius_m: f64,
    /// Also erase wall lines and require more than `min_label_px` pixels, as the released
    /// labeller's code does (off by default: the paper describes only the discs).
    pub erase_lines: bool,
    /// Minimum label pixels when `erase_lines` is on.
    pub min_label_px: usize,
    /// Line detection when `erase_lines` is on.
    pub hough: HoughConfig,
}

impl Default for BootstrapConfig {
    fn default() -> Self {
        Self {
            leg_radius_m: 0.15,
            centre_radius_m: 0.30,
            erase_lines: false,
            min_label_px: 5,
            hough: HoughConfig::default(),
        }
    }
}

/// The bootstrap label map of a scan from the people a detector found in it (laser frame), or
/// `None` when it found nobody.
pub fn bootstrap_labels(
    scan: &LaserScan,
    people_in_laser: &[PersonEstimate],
    geo: &OccupancyConfig,
    cfg: &BootstrapConfig,
) -> Result<Option<GridMap>> {
    check_radius("leg_radius_m", cfg.leg_radius_m)?;
    check_radius("centre_radius_m", cfg.centre_radius_m)?;
    for (index, p) in people_in_laser.iter().enumerate() {
        let legs_ok = p.legs.is_none_or(|[a, b]| a.is_finite() && b.is_finite());
        if !p.position.is_finite() || !legs_ok {
            return Err(LabelError::NonFinite { what: "person", index });
        }
    }
    if people_in_laser.is_empty() {
        return Ok(None);
    }
    let mut map = label_beams(scan, geo, |_, q| {
        people_in_laser.iter().any(|p| match p.legs {
            Some(legs) => legs.iter().any(|l| q.dist(*l) < cfg.leg_radius_m),
            None => q.dist(p.position) < cfg.centre_radius_m,
        })
    })?;
    if cfg.erase_lines {
        erase_lines(&mut map, &cfg.hough);
        if map.count_nonzero() <= cfg.min_label_px {
            return Ok(None);
        }
    }
    Ok(Some(map))
}
