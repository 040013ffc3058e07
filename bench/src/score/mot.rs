//! CLEAR MOT (Bernardin & Stiefelhagen 2008) exactly as TrackEval's `clear.py` computes it, for
//! ground-plane points: per frame, a Hungarian matching that first keeps last frame's pairs
//! (weight 1000) and then maximises similarity, over pairs with similarity >= 0.5.
//!
//! - IDSW: a ground-truth id matched to a different tracker id than the last time it was
//!   matched (any number of frames before).
//! - Frag: per ground-truth id, the number of times its tracking resumes after an interruption.
//! - MT / PT / ML: tracked for > 80 %, 20 .. 80 %, < 20 % of its frames.
//! - MOTP is reported twice: in metres (mean distance of the matched pairs, what the CLEAR paper
//!   defines) and as TrackEval's mean similarity.
//!
//! TrackEval quirk kept for comparability: a frame with no ground truth or no hypotheses does
//! not reset "last frame's pairs", so a one-frame gap in the output is not a fragmentation.
//!
//! ```
//! use scanbench::score::{TrackedPoint, TrackingConfig, TrackingFrame, TrackingSequence, mot};
//! let frame = |hyp_id| TrackingFrame {
//!     gt: vec![TrackedPoint::new(1, 0.0, 0.0)],
//!     hyp: vec![TrackedPoint::new(hyp_id, 0.5, 0.0)],
//! };
//! let seq = TrackingSequence { name: "s".into(), frames: vec![frame(7), frame(8)] };
//! let counts = mot::clear_counts(&seq, &TrackingConfig::default()).unwrap();
//! assert_eq!((counts.tp, counts.idsw), (2, 1));
//! let m = counts.metrics();
//! assert_eq!(m.mota, Some((2.0 - 0.0 - 1.0) / 2.0));
//! assert_eq!(m.motp_m, Some(0.5));
//! ```

use super::error::Result;
use super::ratio::ratio;
use super::tracking::{
    MATCH_SIMILARITY, Prepared, SIM_EPS, TrackingConfig, TrackingSequence, prepare,
};
use scanbench_types::assign::{CostMatrix, MatchPolicy, assign_with};
use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign};

/// The summable CLEAR counts of one or more sequences.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ClearCounts {
    /// Matched pairs.
    pub tp: u64,
    /// Unmatched hypotheses.
    pub fp: u64,
    /// Unmatched ground truth.
    pub fn_: u64,
    /// Identity switches.
    pub idsw: u64,
    /// Mostly tracked ground-truth ids (> 80 % of their frames matched).
    pub mt: u64,
    /// Partially tracked ids (20 % ..= 80 %).
    pub pt: u64,
    /// Mostly lost ids (< 20 %).
    pub ml: u64,
    /// Fragmentations.
    pub frag: u64,
    /// Frames.
    pub frames: u64,
    /// Sum of the matched pairs' similarities (TrackEval's `MOTP_sum`).
    pub motp_sim_sum: f64,
    /// Sum of the matched pairs' distances, metres.
    pub motp_dist_sum_m: f64,
}

impl AddAssign for ClearCounts {
    fn add_assign(&mut self, o: Self) {
        self.tp += o.tp;
        self.fp += o.fp;
        self.fn_ += o.fn_;
        self.idsw += o.idsw;
        self.mt += o.mt;
        self.pt += o.pt;
        self.ml += o.ml;
        self.frag += o.frag;
        self.frames += o.frames;
        self.motp_sim_sum += o.motp_sim_sum;
        self.motp_dist_sum_m += o.motp_dist_sum_m;
    }
}

impl Add for ClearCounts {
    type Output = Self;
    fn add(mut self, o: Self) -> Self {
        self += o;
        self
    }
}

/// CLEAR ratios, each `None` when its denominator is 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClearMetrics {
    /// `1 - (FN + FP + IDSW) / (TP + FN)`.
    pub mota: Option<f64>,
    /// `1 - (FN + FP) / (TP + FN)`.
    pub moda: Option<f64>,
    /// Mean distance of matched pairs, metres.
    pub motp_m: Option<f64>,
    /// Mean similarity of matched pairs (TrackEval's MOTP).
    pub motp_sim: Option<f64>,
    /// `TP / (TP + FN)`.
    pub recall: Option<f64>,
    /// `TP / (TP + FP)`.
    pub precision: Option<f64>,
    /// `MT / (MT + PT + ML)`.
    pub mt_ratio: Option<f64>,
    /// `PT / (MT + PT + ML)`.
    pub pt_ratio: Option<f64>,
    /// `ML / (MT + PT + ML)`.
    pub ml_ratio: Option<f64>,
}

impl ClearCounts {
    /// The ratios, recomputed from these counts.
    pub fn metrics(&self) -> ClearMetrics {
        let gt = (self.tp + self.fn_) as f64;
        let ids = (self.mt + self.pt + self.ml) as f64;
        ClearMetrics {
            mota: ratio(self.tp as f64 - self.fp as f64 - self.idsw as f64, gt),
            moda: ratio(self.tp as f64 - self.fp as f64, gt),
            motp_m: ratio(self.motp_dist_sum_m, self.tp as f64),
            motp_sim: ratio(self.motp_sim_sum, self.tp as f64),
            recall: ratio(self.tp as f64, gt),
            precision: ratio(self.tp as f64, (self.tp + self.fp) as f64),
            mt_ratio: ratio(self.mt as f64, ids),
            pt_ratio: ratio(self.pt as f64, ids),
            ml_ratio: ratio(self.ml as f64, ids),
        }
    }
}

/// CLEAR counts of one sequence.
pub fn clear_counts(seq: &TrackingSequence, cfg: &TrackingConfig) -> Result<ClearCounts> {
    Ok(clear_prepared(&prepare(seq, cfg)?))
}

pub(crate) fn clear_prepared(p: &Prepared) -> ClearCounts {
    let mut c = ClearCounts { frames: p.frames.len() as u64, ..Default::default() };
    let mut gt_id_count = vec![0u64; p.num_gt_ids];
    let mut gt_matched_count = vec![0u64; p.num_gt_ids];
    let mut gt_frag_count = vec![0u64; p.num_gt_ids];
    // Last hypothesis matched to each gt id (ever), and in the previous scored frame.
    let mut prev_hyp: Vec<Option<usize>> = vec![None; p.num_gt_ids];
    let mut prev_step_hyp: Vec<Option<usize>> = vec![None; p.num_gt_ids];

    for f in &p.frames {
        if f.gt.is_empty() {
            c.fp += f.hyp.len() as u64;
            continue;
        }
        if f.hyp.is_empty() {
            c.fn_ += f.gt.len() as u64;
            for &g in &f.gt {
                gt_id_count[g] += 1;
            }
            continue;
        }
        // Maximise 1000 * continuity + similarity over pairs with similarity >= 0.5.
        let costs = CostMatrix::from_fn(f.gt.len(), f.hyp.len(), |r, k| {
            let sim = f.sim(r, k);
            if sim < MATCH_SIMILARITY - SIM_EPS {
                return f64::NAN;
            }
            let continuing = prev_step_hyp[f.gt[r]] == Some(f.hyp[k]);
            -(if continuing { 1000.0 } else { 0.0 } + sim)
        });
        let matches = assign_with(&costs, 0.0, MatchPolicy::MinTotalCost)
            .expect("gate 0 is not NaN")
            .pairs()
            .to_vec();

        for &(r, k) in &matches {
            let (g, h) = (f.gt[r], f.hyp[k]);
            if prev_hyp[g].is_some_and(|prev| prev != h) {
                c.idsw += 1;
            }
        }
        for &g in &f.gt {
            gt_id_count[g] += 1;
        }
        let was_tracked: Vec<bool> = prev_step_hyp.iter().map(Option::is_some).collect();
        prev_step_hyp.fill(None);
        for &(r, k) in &matches {
            let (g, h) = (f.gt[r], f.hyp[k]);
            gt_matched_count[g] += 1;
            prev_hyp[g] = Some(h);
            prev_step_hyp[g] = Some(h);
            if !was_tracked[g] {
                gt_frag_count[g] += 1;
            }
            c.motp_sim_sum += f.sim(r, k);
            c.motp_dist_sum_m += f.dist_m(r, k);
        }
        let n = matches.len() as u64;
        c.tp += n;
        c.fn_ += f.gt.len() as u64 - n;
        c.fp += f.hyp.len() as u64 - n;
    }

    for g in 0..p.num_gt_ids {
        if gt_id_count[g] > 0 {
            let tracked = gt_matched_count[g] as f64 / gt_id_count[g] as f64;
            if tracked > 0.8 {
                c.mt += 1;
            } else if tracked >= 0.2 {
                c.pt += 1;
            }
        }
        c.frag += gt_frag_count[g].saturating_sub(1);
    }
    c.ml = p.num_gt_ids as u64 - c.mt - c.pt;
    c
}
