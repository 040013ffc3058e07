//! Pallet scoring: box AP at IoU 0.5 on scan images, and pose error against the exact pose.
//!
//! Boxes are axis-aligned, in pixels, `x_min <= x_max`, `y_min <= y_max`, with continuous
//! coordinates: the area is `(x_max - x_min) * (y_max - y_min)`, with no `+1` (the `+1` of some
//! detection code treats coordinates as inclusive pixel indices; we do not).
//!
//! Box AP: detections of all images in descending score (ties by image, then index); each takes
//! the unmatched ground-truth box of its image with the highest IoU; IoU >= threshold (0.5) makes
//! it a TP (COCO's `>=`; VOC used `>`), otherwise an FP. Reported both as the area under the
//! precision-recall curve (trapezoid) and as the VOC 2007 11-point AP.
//!
//! Pose error: the pose is the pallet's centre and the heading of its long (1200 mm) axis. A
//! Euro pallet is symmetric under a half turn about its centre (footprint, blocks and boards),
//! so with [`PalletSymmetry::HalfTurn`] (default) a heading error of 180° counts as 0° and the
//! yaw error lies in [0°, 90°]; [`PalletSymmetry::None`] keeps the full [0°, 180°].

use super::error::{Result, ScoreError, finite};
use super::pr::{Outcome, PrCurve};
use scanbench_types::assign::{CostMatrix, assign};
use scanbench_types::{Pose2, wrap_angle};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// An axis-aligned box in image pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PixelBox {
    /// Left, pixels.
    pub x_min: f64,
    /// Top, pixels.
    pub y_min: f64,
    /// Right, pixels.
    pub x_max: f64,
    /// Bottom, pixels.
    pub y_max: f64,
}

impl PixelBox {
    /// Area in square pixels (0 for a degenerate box).
    pub fn area(&self) -> f64 {
        (self.x_max - self.x_min).max(0.0) * (self.y_max - self.y_min).max(0.0)
    }
    /// Intersection over union; 0 when the union is empty.
    pub fn iou(&self, o: &PixelBox) -> f64 {
        let w = (self.x_max.min(o.x_max) - self.x_min.max(o.x_min)).max(0.0);
        let h = (self.y_max.min(o.y_max) - self.y_min.max(o.y_min)).max(0.0);
        let inter = w * h;
        let union = self.area() + o.area() - inter;
        if union > 0.0 { inter / union } else { 0.0 }
    }
    fn validate(&self, ctx: impl Fn() -> String) -> Result<()> {
        for (what, v) in [
            ("x_min", self.x_min),
            ("y_min", self.y_min),
            ("x_max", self.x_max),
            ("y_max", self.y_max),
        ] {
            finite(what, v, &ctx)?;
        }
        if self.x_min > self.x_max || self.y_min > self.y_max {
            return Err(ScoreError::InvalidInput {
                what: "box",
                context: ctx(),
                reason: "needs x_min <= x_max and y_min <= y_max",
            });
        }
        Ok(())
    }
}

/// A detected box with its confidence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScoredBox {
    /// The box.
    pub bbox: PixelBox,
    /// Confidence, higher is more confident.
    pub score: f32,
}

/// One image: the true pallet boxes and the detections.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PalletImage {
    /// Ground-truth boxes.
    pub truth: Vec<PixelBox>,
    /// Detections.
    pub detections: Vec<ScoredBox>,
}

/// Box AP at one IoU threshold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoxApResult {
    /// IoU threshold.
    pub iou_threshold: f64,
    /// Ground-truth boxes.
    pub num_gt: u64,
    /// Detections.
    pub num_detections: u64,
    /// Area under the PR curve, trapezoid.
    pub ap: Option<f64>,
    /// VOC 2007 11-point interpolated AP on the same matching.
    pub ap_11_point: Option<f64>,
    /// Best F1 over thresholds.
    pub peak_f1: Option<f64>,
    /// The curve.
    pub curve: PrCurve,
}

/// Box AP with greedy highest-IoU matching (see the module docs).
pub fn box_ap(images: &[PalletImage], iou_threshold: f64) -> Result<BoxApResult> {
    if !(iou_threshold > 0.0 && iou_threshold <= 1.0) {
        return Err(ScoreError::InvalidConfig {
            field: "iou_threshold",
            value: iou_threshold,
            reason: "must be in (0, 1]",
        });
    }
    let mut order = Vec::new();
    for (t, img) in images.iter().enumerate() {
        for (i, b) in img.truth.iter().enumerate() {
            b.validate(|| format!("image {t} truth box {i}"))?;
        }
        for (i, d) in img.detections.iter().enumerate() {
            d.bbox.validate(|| format!("image {t} detection {i}"))?;
            finite("score", f64::from(d.score), || format!("image {t} detection {i}"))?;
            order.push((t, i));
        }
    }
    order.sort_by(|a, b| {
        let (sa, sb) = (images[a.0].detections[a.1].score, images[b.0].detections[b.1].score);
        sb.total_cmp(&sa).then(a.cmp(b))
    });
    let mut taken: Vec<Vec<bool>> = images.iter().map(|im| vec![false; im.truth.len()]).collect();
    let mut scored = Vec::with_capacity(order.len());
    for &(t, i) in &order {
        let d = &images[t].detections[i];
        let best = images[t]
            .truth
            .iter()
            .enumerate()
            .filter(|(j, _)| !taken[t][*j])
            .map(|(j, g)| (j, g.iou(&d.bbox)))
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)));
        let outcome = match best {
            Some((j, iou)) if iou >= iou_threshold => {
                taken[t][j] = true;
                Outcome::Tp
            }
            _ => Outcome::Fp,
        };
        scored.push((d.score, outcome));
    }
    let num_gt = images.iter().map(|im| im.truth.len() as u64).sum();
    let curve = PrCurve::from_outcomes(scored, num_gt);
    Ok(BoxApResult {
        iou_threshold,
        num_gt,
        num_detections: order.len() as u64,
        ap: curve.ap_trapezoid(),
        ap_11_point: curve.ap_11_point(),
        peak_f1: curve.peak_f1().map(|f| f.0),
        curve,
    })
}

/// Which headings are equivalent for a pallet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PalletSymmetry {
    /// No symmetry: yaw error in [0, π].
    None,
    /// Half-turn symmetry of the Euro pallet: yaw error in [0, π/2].
    #[default]
    HalfTurn,
}

/// Position and heading error of one estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseError {
    /// Centre distance, metres.
    pub position_m: f64,
    /// Absolute heading error, radians.
    pub yaw_rad: f64,
}

impl PoseError {
    /// Heading error in degrees.
    pub fn yaw_deg(&self) -> f64 {
        self.yaw_rad.to_degrees()
    }
}

/// The error of `estimate` against `truth` (both centre poses in one frame).
pub fn pose_error(estimate: &Pose2, truth: &Pose2, symmetry: PalletSymmetry) -> PoseError {
    let d = wrap_angle(estimate.yaw_rad - truth.yaw_rad).abs();
    let yaw_rad = match symmetry {
        PalletSymmetry::None => d,
        PalletSymmetry::HalfTurn => d.min(PI - d),
    };
    PoseError { position_m: estimate.translation().dist(truth.translation()), yaw_rad }
}

/// Pose errors of a set of estimates against the true pallets, matched one-to-one by centre
/// distance within `gate_m` (Hungarian). Summaries are over matched pairs, `None` when none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseErrorSummary {
    /// Matching gate, metres.
    pub gate_m: f64,
    /// Symmetry assumed.
    pub symmetry: PalletSymmetry,
    /// Matched pairs `(estimate index, truth index, error)`.
    pub matched: Vec<(usize, usize, PoseError)>,
    /// True pallets without an estimate.
    pub missed: u64,
    /// Estimates without a pallet.
    pub spurious: u64,
    /// Mean centre error, metres.
    pub mean_position_m: Option<f64>,
    /// Root-mean-square centre error, metres.
    pub rmse_position_m: Option<f64>,
    /// Largest centre error, metres.
    pub max_position_m: Option<f64>,
    /// Mean heading error, degrees.
    pub mean_yaw_deg: Option<f64>,
    /// Root-mean-square heading error, degrees.
    pub rmse_yaw_deg: Option<f64>,
    /// Largest heading error, degrees.
    pub max_yaw_deg: Option<f64>,
}

/// Matches estimates to true pallet poses and summarises the errors.
pub fn pose_errors(
    estimates: &[Pose2],
    truth: &[Pose2],
    gate_m: f64,
    symmetry: PalletSymmetry,
) -> Result<PoseErrorSummary> {
    if gate_m.is_nan() || gate_m < 0.0 {
        return Err(ScoreError::InvalidConfig {
            field: "gate_m",
            value: gate_m,
            reason: "must be >= 0",
        });
    }
    for (what, poses) in [("estimate", estimates), ("truth", truth)] {
        for (i, p) in poses.iter().enumerate() {
            if !p.is_finite() {
                let value =
                    if p.x_m.is_finite() && p.y_m.is_finite() { p.yaw_rad } else { p.x_m + p.y_m };
                return Err(ScoreError::NonFinite {
                    what: "pose",
                    value,
                    context: format!("{what} {i}"),
                });
            }
        }
    }
    let costs = CostMatrix::from_fn(estimates.len(), truth.len(), |e, t| {
        estimates[e].translation().dist(truth[t].translation())
    });
    let a = assign(&costs, gate_m).expect("gate validated");
    let matched: Vec<(usize, usize, PoseError)> = a
        .pairs()
        .iter()
        .map(|&(e, t)| (e, t, pose_error(&estimates[e], &truth[t], symmetry)))
        .collect();
    let n = matched.len() as f64;
    let stats = |get: fn(&PoseError) -> f64| {
        (n > 0.0).then(|| {
            let v: Vec<f64> = matched.iter().map(|m| get(&m.2)).collect();
            let mean = v.iter().sum::<f64>() / n;
            let rmse = (v.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
            (mean, rmse, v.iter().copied().fold(0.0, f64::max))
        })
    };
    let pos = stats(|e| e.position_m);
    let yaw = stats(|e| e.yaw_deg());
    Ok(PoseErrorSummary {
        gate_m,
        symmetry,
        missed: (truth.len() - matched.len()) as u64,
        spurious: (estimates.len() - matched.len()) as u64,
        matched,
        mean_position_m: pos.map(|s| s.0),
        rmse_position_m: pos.map(|s| s.1),
        max_position_m: pos.map(|s| s.2),
        mean_yaw_deg: yaw.map(|s| s.0),
        rmse_yaw_deg: yaw.map(|s| s.1),
        max_yaw_deg: yaw.map(|s| s.2),
    })
}

#[cfg(test)]
#[path = "pallets_tests.rs"]
mod tests;
