//! Precision-recall curves over all score thresholds, and the summaries drawn from them (area
//! by trapezoid, 11-point interpolated AP, peak F1, equal error rate). Shared by people
//! detection AP and pallet box AP.

use super::ratio::ratio;
use serde::{Deserialize, Serialize};

/// One operating point: everything scored `>= threshold` is accepted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PrPoint {
    /// Score threshold (a score present in the data).
    pub threshold: f32,
    /// Accepted true positives.
    pub tp: u64,
    /// Accepted false positives.
    pub fp: u64,
    /// `tp / num_gt`.
    pub recall: f64,
    /// `tp / (tp + fp)`.
    pub precision: f64,
}

/// A precision-recall curve: one point per distinct score, thresholds descending.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrCurve {
    /// Ground-truth objects that count (the recall denominator).
    pub num_gt: u64,
    /// Points in order of descending threshold (recall non-decreasing).
    pub points: Vec<PrPoint>,
}

/// Whether a scored detection was a true or false positive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Outcome {
    Tp,
    Fp,
}

impl PrCurve {
    /// Builds the curve from labelled scored detections (ignored ones already left out).
    /// Detections with equal scores enter together. Returns an empty curve when `num_gt == 0`
    /// (recall undefined).
    pub(crate) fn from_outcomes(mut scored: Vec<(f32, Outcome)>, num_gt: u64) -> Self {
        scored.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut points = Vec::new();
        if num_gt > 0 {
            let (mut tp, mut fp) = (0u64, 0u64);
            for (i, &(score, outcome)) in scored.iter().enumerate() {
                match outcome {
                    Outcome::Tp => tp += 1,
                    Outcome::Fp => fp += 1,
                }
                let last_of_score = scored.get(i + 1).is_none_or(|next| next.0 != score);
                if last_of_score {
                    points.push(PrPoint {
                        threshold: score,
                        tp,
                        fp,
                        recall: tp as f64 / num_gt as f64,
                        precision: tp as f64 / (tp + fp) as f64,
                    });
                }
            }
        }
        Self { num_gt, points }
    }

    /// Area under the curve by the trapezoid rule (as `sklearn.metrics.auc` in DROW /
    /// DR-SPAAM), starting from `(recall 0, precision of the first point)`. `None` when
    /// `num_gt == 0`; 0 when nothing was detected.
    pub fn ap_trapezoid(&self) -> Option<f64> {
        if self.num_gt == 0 {
            return None;
        }
        let Some(first) = self.points.first() else { return Some(0.0) };
        let (mut area, mut r0, mut p0) = (0.0, 0.0, first.precision);
        for p in &self.points {
            area += (p.recall - r0) * (p.precision + p0) / 2.0;
            (r0, p0) = (p.recall, p.precision);
        }
        Some(area)
    }

    /// PASCAL VOC 2007 11-point interpolated AP: the mean over t = 0, 0.1, .., 1 of the best
    /// precision at recall >= t (0 when that recall is never reached). `None` when `num_gt == 0`.
    pub fn ap_11_point(&self) -> Option<f64> {
        if self.num_gt == 0 {
            return None;
        }
        let sum: f64 = (0..=10)
            .map(|i| {
                let t = i as f64 / 10.0;
                self.points
                    .iter()
                    .filter(|p| p.recall >= t)
                    .map(|p| p.precision)
                    .fold(0.0, f64::max)
            })
            .sum();
        Some(sum / 11.0)
    }

    /// The best F1 = `2 TP / (2 TP + FP + FN)` over all thresholds, including accepting
    /// nothing (F1 = 0), with its threshold (`None` for "accept nothing"). `None` when
    /// `num_gt == 0`.
    pub fn peak_f1(&self) -> Option<(f64, Option<f32>)> {
        if self.num_gt == 0 {
            return None;
        }
        let mut best = (0.0, None);
        for p in &self.points {
            let f1 = ratio(2.0 * p.tp as f64, (2 * p.tp + p.fp + self.num_gt - p.tp) as f64)
                .unwrap_or(0.0);
            if f1 > best.0 {
                best = (f1, Some(p.threshold));
            }
        }
        Some(best)
    }

    /// Equal error rate as DROW computes it: at the point where |precision - recall| is
    /// smallest (first such point), `(precision + recall) / 2`. `None` without points.
    pub fn eer(&self) -> Option<f64> {
        let mut best: Option<&PrPoint> = None;
        for p in &self.points {
            let gap = (p.precision - p.recall).abs();
            if best.is_none_or(|b| gap < (b.precision - b.recall).abs()) {
                best = Some(p);
            }
        }
        best.map(|p| (p.precision + p.recall) / 2.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Outcome::{Fp, Tp};

    #[test]
    fn curve_trapezoid_11pt_f1_eer_by_hand() {
        // Scores 0.9 TP, 0.8 FP, 0.7 TP, 0.7 FP (tie: enter together); 4 ground truth.
        let c = PrCurve::from_outcomes(vec![(0.7, Fp), (0.9, Tp), (0.7, Tp), (0.8, Fp)], 4);
        let rp: Vec<(f64, f64)> = c.points.iter().map(|p| (p.recall, p.precision)).collect();
        assert_eq!(rp, vec![(1.0 / 4.0, 1.0), (1.0 / 4.0, 1.0 / 2.0), (2.0 / 4.0, 2.0 / 4.0)]);
        // Trapezoid from (0, 1): 1/4 * 1 + 0 + 1/4 * (1/2 + 1/2) / 2.
        assert_eq!(c.ap_trapezoid(), Some(1.0 / 4.0 + 1.0 / 8.0));
        // 11-point: t = 0, .1, .2 -> 1; t = .3, .4, .5 -> 1/2; t > .5 -> 0.
        assert_eq!(c.ap_11_point(), Some((3.0 * 1.0 + 3.0 * 0.5) / 11.0));
        // F1 at 0.9: 2/(2+0+3) = 2/5; at 0.7: 4/(4+2+2) = 1/2.
        assert_eq!(c.peak_f1(), Some((1.0 / 2.0, Some(0.7))));
        // |P - R| is 0 at the last point.
        assert_eq!(c.eer(), Some(0.5));
    }

    #[test]
    fn degenerate_curves() {
        let none = PrCurve::from_outcomes(vec![], 3);
        assert_eq!(none.ap_trapezoid(), Some(0.0));
        assert_eq!(none.ap_11_point(), Some(0.0));
        assert_eq!(none.peak_f1(), Some((0.0, None)));
        assert_eq!(none.eer(), None);
        let no_gt = PrCurve::from_outcomes(vec![(0.5, Fp)], 0);
        assert_eq!(no_gt.ap_trapezoid(), None);
        assert_eq!(no_gt.ap_11_point(), None);
        assert_eq!(no_gt.peak_f1(), None);
        let all_fp = PrCurve::from_outcomes(vec![(0.5, Fp), (0.4, Fp)], 2);
        assert_eq!(all_fp.ap_trapezoid(), Some(0.0));
        assert_eq!(all_fp.peak_f1(), Some((0.0, None)));
    }
}
