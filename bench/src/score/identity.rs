//! Identity metrics (Ristani et al. 2016) as TrackEval's `identity.py`: one global one-to-one
//! assignment between ground-truth ids and tracker ids maximising the number of frames in which
//! the pair is within the match distance (similarity >= 0.5); IDTP counts those frames, every
//! other ground-truth detection is an IDFN and every other hypothesis an IDFP.
//!
//! ```
//! use scanbench::score::{TrackedPoint, TrackingConfig, TrackingFrame, TrackingSequence, identity};
//! // One person, tracked as id 7 for two frames, then as id 8 for one.
//! let frame = |hyp_id| TrackingFrame {
//!     gt: vec![TrackedPoint::new(1, 0.0, 0.0)],
//!     hyp: vec![TrackedPoint::new(hyp_id, 0.1, 0.0)],
//! };
//! let seq = TrackingSequence { name: "s".into(), frames: vec![frame(7), frame(7), frame(8)] };
//! let c = identity::identity_counts(&seq, &TrackingConfig::default()).unwrap();
//! assert_eq!((c.idtp, c.idfn, c.idfp), (2, 1, 1));
//! assert_eq!(c.metrics().idf1, Some(2.0 / (2.0 + 0.5 * 1.0 + 0.5 * 1.0)));
//! ```

use super::error::Result;
use super::ratio::ratio;
use super::tracking::{
    MATCH_SIMILARITY, Prepared, SIM_EPS, TrackingConfig, TrackingSequence, prepare,
};
use scanbench_types::assign::{CostMatrix, MatchPolicy, assign_with};
use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign};

/// The summable identity counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct IdentityCounts {
    /// Identity true positives.
    pub idtp: u64,
    /// Identity false positives.
    pub idfp: u64,
    /// Identity false negatives.
    pub idfn: u64,
}

impl AddAssign for IdentityCounts {
    fn add_assign(&mut self, o: Self) {
        self.idtp += o.idtp;
        self.idfp += o.idfp;
        self.idfn += o.idfn;
    }
}

impl Add for IdentityCounts {
    type Output = Self;
    fn add(mut self, o: Self) -> Self {
        self += o;
        self
    }
}

/// Identity ratios, `None` when the denominator is 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IdentityMetrics {
    /// `IDTP / (IDTP + 0.5 IDFP + 0.5 IDFN)`.
    pub idf1: Option<f64>,
    /// `IDTP / (IDTP + IDFP)`.
    pub idp: Option<f64>,
    /// `IDTP / (IDTP + IDFN)`.
    pub idr: Option<f64>,
}

impl IdentityCounts {
    /// The ratios, recomputed from these counts.
    pub fn metrics(&self) -> IdentityMetrics {
        let (tp, fp, fn_) = (self.idtp as f64, self.idfp as f64, self.idfn as f64);
        IdentityMetrics {
            idf1: ratio(tp, tp + 0.5 * fp + 0.5 * fn_),
            idp: ratio(tp, tp + fp),
            idr: ratio(tp, tp + fn_),
        }
    }
}

/// Identity counts of one sequence.
pub fn identity_counts(seq: &TrackingSequence, cfg: &TrackingConfig) -> Result<IdentityCounts> {
    Ok(identity_prepared(&prepare(seq, cfg)?))
}

pub(crate) fn identity_prepared(p: &Prepared) -> IdentityCounts {
    let (ng, nh) = (p.num_gt_ids, p.num_hyp_ids);
    // Frames in which gt id g and tracker id h are within the match distance.
    let mut potential = vec![0u64; ng * nh];
    for f in &p.frames {
        for (r, &g) in f.gt.iter().enumerate() {
            for (k, &h) in f.hyp.iter().enumerate() {
                if f.sim(r, k) >= MATCH_SIMILARITY - SIM_EPS {
                    potential[g * nh + h] += 1;
                }
            }
        }
    }
    // Maximise the total potential over one-to-one id pairs (a maximum-weight matching, not a
    // maximum-cardinality one; pairs with 0 never help).
    let costs = CostMatrix::from_fn(ng, nh, |g, h| match potential[g * nh + h] {
        0 => f64::NAN,
        n => -(n as f64),
    });
    let idtp: u64 = assign_with(&costs, 0.0, MatchPolicy::MinTotalCost)
        .expect("gate 0 is not NaN")
        .pairs()
        .iter()
        .map(|&(g, h)| potential[g * nh + h])
        .sum();
    IdentityCounts {
        idtp,
        idfn: p.num_gt_dets() as u64 - idtp,
        idfp: p.num_hyp_dets() as u64 - idtp,
    }
}
