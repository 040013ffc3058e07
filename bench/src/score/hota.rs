//! HOTA (Luiten et al. 2021) as TrackEval's `hota.py`, for ground-plane points.
//!
//! For each α in 0.05, 0.10, .., 0.95 (19 thresholds): per frame, a Hungarian matching that
//! maximises `global_alignment(g, h) * sim` (the global alignment is the Jaccard overlap of the two
//! ids' whole trajectories, weighted by similarity), keeping pairs with `sim >= α`. Then
//! `DetA = TP / (TP + FN + FP)`, `AssA = mean over TP of |TPA| / (|TPA| + |FNA| + |FPA|)`,
//! `LocA = mean similarity of TP`, `HOTA = sqrt(DetA * AssA)`. The headline numbers are the means
//! over α.
//!
//! Undefined values: per α, a ratio with a zero denominator is `None`; when there are objects but
//! no TP at some α, HOTA_α = 0 (DetA_α = 0 and AssA_α <= 1). The α-means follow TrackEval so they
//! can be compared with it: an α without TP counts AssA_α = 0 and LocA_α = 1 in the mean. The
//! means are `None` only when there is nothing at all to score (no ground truth, no hypotheses).
//!
//! Sequences combine by summing [`HotaCounts`] (TP, FN, FP and the per-TP association and
//! localisation sums), which equals TrackEval's TP-weighted combination.

use super::error::Result;
use super::ratio::ratio;
use super::tracking::{Prepared, SIM_EPS, TrackingConfig, TrackingSequence, prepare};
use scanbench_types::assign::{CostMatrix, MatchPolicy, assign_with};
use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign};

/// Number of localisation thresholds.
pub const NUM_ALPHAS: usize = 19;

/// The thresholds α = 0.05 + 0.05 k, k = 0..19, computed as `np.arange(0.05, 0.99, 0.05)`.
pub fn alphas() -> [f64; NUM_ALPHAS] {
    std::array::from_fn(|k| 0.05 + k as f64 * 0.05)
}

/// The summable HOTA counts, one entry per α.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct HotaCounts {
    /// Matched pairs.
    pub tp: [u64; NUM_ALPHAS],
    /// Unmatched ground truth.
    pub fn_: [u64; NUM_ALPHAS],
    /// Unmatched hypotheses.
    pub fp: [u64; NUM_ALPHAS],
    /// Sum over TP of the pair's association accuracy `|TPA| / (|TPA| + |FNA| + |FPA|)`.
    pub ass_a_sum: [f64; NUM_ALPHAS],
    /// Sum over TP of the association recall `|TPA| / (|TPA| + |FNA|)`.
    pub ass_re_sum: [f64; NUM_ALPHAS],
    /// Sum over TP of the association precision `|TPA| / (|TPA| + |FPA|)`.
    pub ass_pr_sum: [f64; NUM_ALPHAS],
    /// Sum over TP of the similarity.
    pub loc_sum: [f64; NUM_ALPHAS],
}

impl AddAssign for HotaCounts {
    fn add_assign(&mut self, o: Self) {
        for a in 0..NUM_ALPHAS {
            self.tp[a] += o.tp[a];
            self.fn_[a] += o.fn_[a];
            self.fp[a] += o.fp[a];
            self.ass_a_sum[a] += o.ass_a_sum[a];
            self.ass_re_sum[a] += o.ass_re_sum[a];
            self.ass_pr_sum[a] += o.ass_pr_sum[a];
            self.loc_sum[a] += o.loc_sum[a];
        }
    }
}

impl Add for HotaCounts {
    type Output = Self;
    fn add(mut self, o: Self) -> Self {
        self += o;
        self
    }
}

/// HOTA at one α.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HotaAtAlpha {
    /// The similarity threshold α.
    pub alpha: f64,
    /// `sqrt(DetA * AssA)` (0 when there are objects but no TP).
    pub hota: Option<f64>,
    /// `TP / (TP + FN + FP)`.
    pub det_a: Option<f64>,
    /// `TP / (TP + FN)`.
    pub det_re: Option<f64>,
    /// `TP / (TP + FP)`.
    pub det_pr: Option<f64>,
    /// Mean association accuracy over TP.
    pub ass_a: Option<f64>,
    /// Mean association recall over TP.
    pub ass_re: Option<f64>,
    /// Mean association precision over TP.
    pub ass_pr: Option<f64>,
    /// Mean similarity over TP.
    pub loc_a: Option<f64>,
}

/// The α-means (TrackEval's headline numbers) and the per-α values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HotaMetrics {
    /// Mean HOTA over α.
    pub hota: Option<f64>,
    /// Mean DetA.
    pub det_a: Option<f64>,
    /// Mean AssA.
    pub ass_a: Option<f64>,
    /// Mean LocA.
    pub loc_a: Option<f64>,
    /// Mean DetRe.
    pub det_re: Option<f64>,
    /// Mean DetPr.
    pub det_pr: Option<f64>,
    /// Mean AssRe.
    pub ass_re: Option<f64>,
    /// Mean AssPr.
    pub ass_pr: Option<f64>,
    /// HOTA at α = 0.05 (TrackEval's `HOTA(0)`).
    pub hota_0: Option<f64>,
    /// The 19 per-α values.
    pub per_alpha: Vec<HotaAtAlpha>,
}

impl HotaCounts {
    /// The ratios, recomputed from these counts.
    pub fn metrics(&self) -> HotaMetrics {
        let per_alpha: Vec<HotaAtAlpha> = alphas()
            .iter()
            .enumerate()
            .map(|(a, &alpha)| {
                let (tp, fn_, fp) = (self.tp[a] as f64, self.fn_[a] as f64, self.fp[a] as f64);
                let det_a = ratio(tp, tp + fn_ + fp);
                let ass_a = ratio(self.ass_a_sum[a], tp);
                let hota = match (det_a, ass_a) {
                    (Some(d), Some(s)) => Some((d * s).sqrt()),
                    (Some(_), None) => Some(0.0),
                    _ => None,
                };
                HotaAtAlpha {
                    alpha,
                    hota,
                    det_a,
                    det_re: ratio(tp, tp + fn_),
                    det_pr: ratio(tp, tp + fp),
                    ass_a,
                    ass_re: ratio(self.ass_re_sum[a], tp),
                    ass_pr: ratio(self.ass_pr_sum[a], tp),
                    loc_a: ratio(self.loc_sum[a], tp),
                }
            })
            .collect();
        let anything = (0..NUM_ALPHAS).any(|a| self.tp[a] + self.fn_[a] + self.fp[a] > 0);
        // TrackEval's α-mean: a missing value counts as `fill` (0 for ratios, 1 for LocA).
        let mean = |get: fn(&HotaAtAlpha) -> Option<f64>, fill: f64| {
            anything.then(|| {
                per_alpha.iter().map(|h| get(h).unwrap_or(fill)).sum::<f64>() / NUM_ALPHAS as f64
            })
        };
        HotaMetrics {
            hota: mean(|h| h.hota, 0.0),
            det_a: mean(|h| h.det_a, 0.0),
            ass_a: mean(|h| h.ass_a, 0.0),
            loc_a: mean(|h| h.loc_a, 1.0),
            det_re: mean(|h| h.det_re, 0.0),
            det_pr: mean(|h| h.det_pr, 0.0),
            ass_re: mean(|h| h.ass_re, 0.0),
            ass_pr: mean(|h| h.ass_pr, 0.0),
            hota_0: per_alpha[0].hota,
            per_alpha,
        }
    }
}

/// HOTA counts of one sequence.
pub fn hota_counts(seq: &TrackingSequence, cfg: &TrackingConfig) -> Result<HotaCounts> {
    Ok(hota_prepared(&prepare(seq, cfg)?))
}

pub(crate) fn hota_prepared(p: &Prepared) -> HotaCounts {
    let (ng, nh) = (p.num_gt_ids, p.num_hyp_ids);
    let mut c = HotaCounts::default();
    // Global alignment: similarity-weighted, per-frame-normalised co-occurrence of id pairs.
    let mut potential = vec![0.0f64; ng * nh];
    let mut gt_id_count = vec![0u64; ng];
    let mut hyp_id_count = vec![0u64; nh];
    for f in &p.frames {
        let (rows, cols) = (f.gt.len(), f.hyp.len());
        let row_sum: Vec<f64> = (0..rows).map(|r| (0..cols).map(|k| f.sim(r, k)).sum()).collect();
        let col_sum: Vec<f64> = (0..cols).map(|k| (0..rows).map(|r| f.sim(r, k)).sum()).collect();
        for r in 0..rows {
            for k in 0..cols {
                let denom = row_sum[r] + col_sum[k] - f.sim(r, k);
                if denom > SIM_EPS {
                    potential[f.gt[r] * nh + f.hyp[k]] += f.sim(r, k) / denom;
                }
            }
        }
        for &g in &f.gt {
            gt_id_count[g] += 1;
        }
        for &h in &f.hyp {
            hyp_id_count[h] += 1;
        }
    }
    let alignment: Vec<f64> = (0..ng * nh)
        .map(|i| {
            let (g, h) = (i / nh.max(1), i % nh.max(1));
            potential[i] / (gt_id_count[g] as f64 + hyp_id_count[h] as f64 - potential[i])
        })
        .collect();

    let alphas = alphas();
    let mut matches_count = vec![vec![0u64; ng * nh]; NUM_ALPHAS];
    for f in &p.frames {
        let (rows, cols) = (f.gt.len() as u64, f.hyp.len() as u64);
        if rows == 0 || cols == 0 {
            for a in 0..NUM_ALPHAS {
                c.fn_[a] += rows;
                c.fp[a] += cols;
            }
            continue;
        }
        // Maximum-weight matching on alignment * similarity (pairs with weight 0 never survive
        // the α filter, so they are left out).
        let costs = CostMatrix::from_fn(f.gt.len(), f.hyp.len(), |r, k| {
            let w = alignment[f.gt[r] * nh + f.hyp[k]] * f.sim(r, k);
            if w > 0.0 { -w } else { f64::NAN }
        });
        let matched =
            assign_with(&costs, 0.0, MatchPolicy::MinTotalCost).expect("gate 0 is not NaN");
        for (a, &alpha) in alphas.iter().enumerate() {
            let mut n = 0u64;
            for &(r, k) in matched.pairs() {
                let sim = f.sim(r, k);
                if sim >= alpha - SIM_EPS {
                    n += 1;
                    c.loc_sum[a] += sim;
                    matches_count[a][f.gt[r] * nh + f.hyp[k]] += 1;
                }
            }
            c.tp[a] += n;
            c.fn_[a] += rows - n;
            c.fp[a] += cols - n;
        }
    }
    for (a, counts) in matches_count.iter().enumerate() {
        for (i, &m) in counts.iter().enumerate().filter(|(_, m)| **m > 0) {
            let (g, h) = (i / nh, i % nh);
            let (m, gc, hc) = (m as f64, gt_id_count[g] as f64, hyp_id_count[h] as f64);
            c.ass_a_sum[a] += m * m / (gc + hc - m);
            c.ass_re_sum[a] += m * m / gc;
            c.ass_pr_sum[a] += m * m / hc;
        }
    }
    c
}
