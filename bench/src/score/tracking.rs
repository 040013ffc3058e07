//! Tracking inputs (ground-truth and hypothesis points with ids, per frame) and the per-frame
//! similarity matrices that CLEAR MOT, identity and HOTA share.

use super::error::{Result, ScoreError, finite};
use scanbench_types::Point2;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One object at one frame: its id and ground-plane position (metres, any common frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackedPoint {
    /// Ground-truth person id or tracker id.
    pub id: u64,
    /// Position, metres.
    pub position: Point2,
}

impl TrackedPoint {
    /// A point with an id.
    pub fn new(id: u64, x_m: f64, y_m: f64) -> Self {
        Self { id, position: Point2::new(x_m, y_m) }
    }
}

/// The ground truth and the hypotheses (tracker output) at one frame.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TrackingFrame {
    /// Ground-truth objects (each id at most once).
    pub gt: Vec<TrackedPoint>,
    /// Tracker output (each id at most once).
    pub hyp: Vec<TrackedPoint>,
}

/// A sequence of frames scored together. Ids are local to a sequence.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TrackingSequence {
    /// Name, for reports and error messages.
    pub name: String,
    /// Frames in time order.
    pub frames: Vec<TrackingFrame>,
}

/// The similarity used by every tracking metric, TrackEval's Euclidean similarity for points:
/// `sim(d) = max(0, 1 - d / zero_distance_m)` with `zero_distance_m = 2 * match_distance_m`.
/// CLEAR MOT and IDF1 match pairs with `sim >= 0.5`, i.e. `d <= match_distance_m`; HOTA
/// sweeps `sim >= α` for α = 0.05 .. 0.95, i.e. `d <= (1 - α) * zero_distance_m`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackingConfig {
    /// Match distance of CLEAR MOT and IDF1, metres (default 1.0: TrackEval's 2 m zero distance).
    pub match_distance_m: f64,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        Self { match_distance_m: 1.0 }
    }
}

/// TrackEval's CLEAR / identity similarity threshold.
pub(crate) const MATCH_SIMILARITY: f64 = 0.5;

impl TrackingConfig {
    /// A config with the given CLEAR / IDF1 match distance in metres.
    pub fn with_match_distance_m(match_distance_m: f64) -> Self {
        Self { match_distance_m }
    }
    /// Distance at which the similarity reaches 0, metres.
    pub fn zero_distance_m(&self) -> f64 {
        2.0 * self.match_distance_m
    }
    /// `max(0, 1 - d / zero_distance_m)`.
    pub fn similarity(&self, distance_m: f64) -> f64 {
        (1.0 - distance_m / self.zero_distance_m()).max(0.0)
    }
    /// Errors unless the match distance is finite and positive.
    pub fn validate(&self) -> Result<()> {
        if self.match_distance_m.is_finite() && self.match_distance_m > 0.0 {
            Ok(())
        } else {
            Err(ScoreError::InvalidConfig {
                field: "match_distance_m",
                value: self.match_distance_m,
                reason: "must be finite and > 0",
            })
        }
    }
    /// One line for reports: the distances and similarity used.
    pub fn describe(&self) -> String {
        format!(
            "similarity max(0, 1 - d / {z} m); CLEAR MOT and IDF1 match at similarity >= 0.5 \
             (d <= {m} m); HOTA averages alpha = 0.05..0.95 (d <= (1 - alpha) * {z} m)",
            z = self.zero_distance_m(),
            m = self.match_distance_m
        )
    }
}

/// TrackEval's tolerance on similarity thresholds (`np.finfo('float').eps`).
pub(crate) const SIM_EPS: f64 = f64::EPSILON;

/// One frame with ids replaced by dense per-sequence indices (sorted by id) and the
/// `gt × hyp` distance and similarity matrices (row-major).
#[derive(Debug, Clone)]
pub(crate) struct PreparedFrame {
    pub gt: Vec<usize>,
    pub hyp: Vec<usize>,
    pub dist_m: Vec<f64>,
    pub sim: Vec<f64>,
}

impl PreparedFrame {
    pub fn sim(&self, g: usize, h: usize) -> f64 {
        self.sim[g * self.hyp.len() + h]
    }
    pub fn dist_m(&self, g: usize, h: usize) -> f64 {
        self.dist_m[g * self.hyp.len() + h]
    }
}

/// A validated sequence ready for the metrics.
#[derive(Debug, Clone)]
pub(crate) struct Prepared {
    pub num_gt_ids: usize,
    pub num_hyp_ids: usize,
    pub frames: Vec<PreparedFrame>,
}

impl Prepared {
    pub fn num_gt_dets(&self) -> usize {
        self.frames.iter().map(|f| f.gt.len()).sum()
    }
    pub fn num_hyp_dets(&self) -> usize {
        self.frames.iter().map(|f| f.hyp.len()).sum()
    }
}

/// Validates a sequence (finite positions, ids unique per frame and side) and computes the
/// similarity matrices. Objects inside a frame are ordered by id, so the input order never
/// changes a result.
pub(crate) fn prepare(seq: &TrackingSequence, cfg: &TrackingConfig) -> Result<Prepared> {
    cfg.validate()?;
    let index = |side: &'static str, get: fn(&TrackingFrame) -> &Vec<TrackedPoint>| {
        let mut ids = BTreeMap::new();
        for (t, frame) in seq.frames.iter().enumerate() {
            let mut seen = std::collections::BTreeSet::new();
            for p in get(frame) {
                let ctx = || format!("sequence '{}' frame {t} {side} id {}", seq.name, p.id);
                finite("x_m", p.position.x, ctx)?;
                finite("y_m", p.position.y, ctx)?;
                if !seen.insert(p.id) {
                    return Err(ScoreError::DuplicateId {
                        side,
                        id: p.id,
                        frame: t as u64,
                        sequence: seq.name.clone(),
                    });
                }
                ids.insert(p.id, 0usize);
            }
        }
        for (k, v) in ids.values_mut().enumerate() {
            *v = k;
        }
        Ok::<_, ScoreError>(ids)
    };
    let gt_ids = index("ground truth", |f| &f.gt)?;
    let hyp_ids = index("hypothesis", |f| &f.hyp)?;
    let frames = seq
        .frames
        .iter()
        .map(|frame| {
            let mut gt: Vec<&TrackedPoint> = frame.gt.iter().collect();
            let mut hyp: Vec<&TrackedPoint> = frame.hyp.iter().collect();
            gt.sort_by_key(|p| p.id);
            hyp.sort_by_key(|p| p.id);
            let mut dist_m = Vec::with_capacity(gt.len() * hyp.len());
            for g in &gt {
                for h in &hyp {
                    dist_m.push(g.position.dist(h.position));
                }
            }
            let sim = dist_m.iter().map(|&d| cfg.similarity(d)).collect();
            PreparedFrame {
                gt: gt.iter().map(|p| gt_ids[&p.id]).collect(),
                hyp: hyp.iter().map(|p| hyp_ids[&p.id]).collect(),
                dist_m,
                sim,
            }
        })
        .collect();
    Ok(Prepared { num_gt_ids: gt_ids.len(), num_hyp_ids: hyp_ids.len(), frames })
}
