//! From a leg-probability map to legs and people: threshold, blobs, centroids, pairing.
//!
//! Original ([`PostprocessConfig::original`]): the sigmoid output min-max normalised per image to
//! 0..255, rounded to `u8` (OpenCV's `convertTo`, ties to even) and kept where `> 200`; every
//! border OpenCV's `findContours(RETR_TREE)` returns is a leg at its contour's polygon centroid
//! (`m10 / (m00 + 1e-5)`), so a 1-pixel or 1-pixel-thin blob, whose contour has zero area, is a
//! phantom leg at pixel (0, 0), i.e. (0, 2.56) m; then the pairing stops at the first failing
//! pair. Corrected default ([`PostprocessConfig::corrected`]): an absolute probability
//! threshold, 8-connected blobs, the probability-weighted mass centroid of each blob, and a
//! pairing that continues past failing pairs.

use super::contours::{find_contours, opencv_centroid};
use super::error::{PetraError, Result};
use super::grid::GridMap;
use super::pairing::{LegEstimate, PairingConfig, PeopleFrame, pair_legs};
use super::raster::OccupancyConfig;
use serde::{Deserialize, Serialize};

/// How leg pixels are chosen from the probability map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum ThresholdMode {
    /// The original: min-max to 0..255 per image, then `> level` (PeTra: 200). The brightest
    /// pixel passes even in an empty scene.
    PerImageMinMax {
        /// Level on the 0..255 scale.
        level: u8,
    },
    /// Probability strictly above `probability` (calibrate it with
    /// [`calibrate_absolute_threshold`]).
    Absolute {
        /// Probability threshold in [0, 1).
        probability: f32,
    },
}

/// Post-processing options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PostprocessConfig {
    /// Leg-pixel selection.
    pub threshold: ThresholdMode,
    /// Legs from OpenCV-style contours (all borders, polygon centroids, the zero-area phantom
    /// at pixel (0, 0)); off: 8-connected blobs and their probability-weighted centroids.
    pub opencv_centroids: bool,
    /// Blobs with fewer pixels are ignored (corrected centroids only).
    pub min_blob_px: usize,
    /// Leg pairing.
    pub pairing: PairingConfig,
}

impl PostprocessConfig {
    /// The original's post-processing.
    pub const fn original() -> Self {
        Self {
            threshold: ThresholdMode::PerImageMinMax { level: 200 },
            opencv_centroids: true,
            min_blob_px: 1,
            pairing: PairingConfig::original(),
        }
    }
    /// The corrected default (absolute threshold 0.5 until calibrated).
    pub const fn corrected() -> Self {
        Self {
            threshold: ThresholdMode::Absolute { probability: 0.5 },
            opencv_centroids: false,
            min_blob_px: 1,
            pairing: PairingConfig::corrected(),
        }
    }

    /// Checks thresholds and distances.
    pub fn validate(&self) -> Result<()> {
        if let ThresholdMode::Absolute { probability } = self.threshold
            && !(0.0..1.0).contains(&probability)
        {
            return Err(PetraError::InvalidConfig {
                field: "threshold.probability",
                reason: format!("must be in [0, 1), got {probability}"),
            });
        }
        let p = &self.pairing;
        if !(p.min_leg_distance_m.is_finite()
            && p.max_leg_distance_m.is_finite()
            && 0.0 <= p.min_leg_distance_m
            && p.min_leg_distance_m < p.max_leg_distance_m)
        {
            return Err(PetraError::InvalidConfig {
                field: "pairing",
                reason: format!(
                    "need 0 <= min_leg_distance_m < max_leg_distance_m, got {} and {}",
                    p.min_leg_distance_m, p.max_leg_distance_m
                ),
            });
        }
        Ok(())
    }
}

impl Default for PostprocessConfig {
    fn default() -> Self {
        Self::corrected()
    }
}

/// The leg-pixel mask of a probability map (values in [0, 1]).
pub fn leg_mask(probabilities: &GridMap, mode: ThresholdMode) -> Result<Vec<bool>> {
    if let Some(i) = probabilities.cells.iter().position(|v| !v.is_finite()) {
        return Err(PetraError::Model(format!(
            "probability map has a non-finite value at cell {i}"
        )));
    }
    Ok(match mode {
        ThresholdMode::Absolute { probability } => {
            probabilities.cells.iter().map(|&p| p > probability).collect()
        }
        ThresholdMode::PerImageMinMax { level } => {
            let (lo, hi) = min_max(&probabilities.cells);
            // cv::normalize(NORM_MINMAX): a flat image maps to 0.
            let scale = if hi - lo > f64::EPSILON { 255.0 / (hi - lo) } else { 0.0 };
            probabilities
                .cells
                .iter()
                .map(|&p| {
                    let v = ((p as f64 - lo) * scale) as f32;
                    v.round_ties_even().clamp(0.0, 255.0) as u8 > level
                })
                .collect()
        }
    })
}

fn min_max(v: &[f32]) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
        (lo.min(x as f64), hi.max(x as f64))
    })
}

/// Legs (laser frame) from a probability map.
pub fn extract_legs(
    probabilities: &GridMap,
    geometry: &OccupancyConfig,
    cfg: &PostprocessConfig,
) -> Result<Vec<LegEstimate>> {
    cfg.validate()?;
    let n = geometry.size_px;
    if probabilities.size_px != n || probabilities.cells.len() != n * n {
        return Err(PetraError::MapSize {
            what: "probability map",
            expected: n,
            expected_len: n * n,
            got: probabilities.cells.len(),
        });
    }
    let mask = leg_mask(probabilities, cfg.threshold)?;
    let legs = if cfg.opencv_centroids {
        find_contours(&mask, n)
            .iter()
            .map(|c| {
                let (cx, cy) = opencv_centroid(&c.points);
                let score = c
                    .points
                    .iter()
                    .map(|&(x, y)| probabilities.cells[y as usize * n + x as usize])
                    .fold(0.0f32, f32::max);
                LegEstimate {
                    position: geometry.pixel_to_point(cy as f64, cx as f64),
                    score,
                    area_px: c.points.len(),
                }
            })
            .collect()
    } else {
        blobs(&mask, n)
            .into_iter()
            .filter(|b| b.len() >= cfg.min_blob_px.max(1))
            .map(|b| {
                let (mut w, mut wr, mut wc, mut best) = (0.0f64, 0.0f64, 0.0f64, 0.0f32);
                for &(r, c) in &b {
                    let p = probabilities.cells[r * n + c];
                    let pw = (p as f64).max(1e-12);
                    w += pw;
                    wr += pw * r as f64;
                    wc += pw * c as f64;
                    best = best.max(p);
                }
                LegEstimate {
                    position: geometry.pixel_to_point(wr / w, wc / w),
                    score: best,
                    area_px: b.len(),
                }
            })
            .collect()
    };
    Ok(legs)
}

/// Legs paired into people (laser frame) from a probability map.
pub fn people_from_probabilities(
    probabilities: &GridMap,
    geometry: &OccupancyConfig,
    cfg: &PostprocessConfig,
) -> Result<PeopleFrame> {
    Ok(pair_legs(extract_legs(probabilities, geometry, cfg)?, &cfg.pairing))
}

/// 8-connected blobs of a mask, each a list of `(row, col)`, in raster order of their first
/// pixel.
pub fn blobs(mask: &[bool], size: usize) -> Vec<Vec<(usize, usize)>> {
    let mut seen = vec![false; mask.len()];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut blob = Vec::new();
        while let Some(i) = stack.pop() {
            let (r, c) = (i / size, i % size);
            blob.push((r, c));
            for dr in -1i64..=1 {
                for dc in -1i64..=1 {
                    let (rr, cc) = (r as i64 + dr, c as i64 + dc);
                    if rr < 0 || cc < 0 || rr >= size as i64 || cc >= size as i64 {
                        continue;
                    }
                    let j = rr as usize * size + cc as usize;
                    if mask[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        blob.sort_unstable();
        out.push(blob);
    }
    out
}

/// The absolute probability threshold that maximises pixel-level F1 of `probabilities`
/// against 0/1 `labels` over thresholds `0.05, 0.10, …, 0.95` (ties: the lower threshold).
/// Errors when the pairs differ in size or no label pixel exists.
pub fn calibrate_absolute_threshold(samples: &[(&GridMap, &GridMap)]) -> Result<f32> {
    const STEPS: usize = 19;
    let mut tp = [0u64; STEPS];
    let mut fp = [0u64; STEPS];
    let mut positives = 0u64;
    for (k, (p, l)) in samples.iter().enumerate() {
        if p.cells.len() != l.cells.len() {
            return Err(PetraError::MapSize {
                what: "calibration label map",
                expected: p.size_px,
                expected_len: p.cells.len(),
                got: l.cells.len(),
            });
        }
        if p.cells.iter().any(|v| !v.is_finite()) {
            return Err(PetraError::Model(format!(
                "calibration sample {k} has a non-finite value"
            )));
        }
        for (&pv, &lv) in p.cells.iter().zip(&l.cells) {
            let truth = lv > 0.5;
            positives += truth as u64;
            for s in 0..STEPS {
                if pv > threshold_at(s) {
                    if truth {
                        tp[s] += 1;
                    } else {
                        fp[s] += 1;
                    }
                }
            }
        }
    }
    if positives == 0 {
        return Err(PetraError::InvalidConfig {
            field: "calibration samples",
            reason: "no label pixel in any sample".into(),
        });
    }
    let f1 = |s: usize| 2.0 * tp[s] as f64 / (positives + tp[s] + fp[s]) as f64;
    let best = (0..STEPS).fold(0, |b, s| if f1(s) > f1(b) { s } else { b });
    Ok(threshold_at(best))
}

fn threshold_at(step: usize) -> f32 {
    (step + 1) as f32 / 20.0
}
