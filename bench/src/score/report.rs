//! All tracking metrics of a set of sequences in one report, per sequence and combined (by
//! summing counts), as JSON or a Markdown table. Every report states its match distance.
//!
//! ```
//! use scanbench::score::{TrackedPoint, TrackingConfig, TrackingFrame, TrackingSequence};
//! use scanbench::score::report::score_tracking;
//! let frame = TrackingFrame {
//!     gt: vec![TrackedPoint::new(1, 0.0, 0.0)],
//!     hyp: vec![TrackedPoint::new(5, 0.0, 0.0)],
//! };
//! let seq = TrackingSequence { name: "perfect".into(), frames: vec![frame.clone(), frame] };
//! let r = score_tracking(&[seq], &TrackingConfig::default()).unwrap();
//! assert_eq!(r.combined.clear.mota, Some(1.0));
//! assert_eq!(r.combined.identity.idf1, Some(1.0));
//! assert_eq!(r.combined.hota.hota, Some(1.0));
//! assert!(r.to_markdown().contains("d <= 1 m"));
//! ```

use super::error::{Result, ScoreError};
use super::hota::{HotaCounts, HotaMetrics, hota_prepared};
use super::identity::{IdentityCounts, IdentityMetrics, identity_prepared};
use super::mot::{ClearCounts, ClearMetrics, clear_prepared};
use super::ratio::fmt_opt;
use super::tracking::{TrackingConfig, TrackingSequence, prepare};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// The summable counts of every tracking metric.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TrackingCounts {
    /// CLEAR MOT counts.
    pub clear: ClearCounts,
    /// Identity counts.
    pub identity: IdentityCounts,
    /// HOTA counts.
    pub hota: HotaCounts,
}

impl std::ops::AddAssign for TrackingCounts {
    fn add_assign(&mut self, o: Self) {
        self.clear += o.clear;
        self.identity += o.identity;
        self.hota += o.hota;
    }
}

/// Counts and the metrics recomputed from them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackingScores {
    /// Sequence name, or `"COMBINED"`.
    pub name: String,
    /// Ground-truth ids.
    pub num_gt_ids: u64,
    /// Tracker ids.
    pub num_hyp_ids: u64,
    /// The counts.
    pub counts: TrackingCounts,
    /// CLEAR MOT.
    pub clear: ClearMetrics,
    /// IDF1, IDP, IDR.
    pub identity: IdentityMetrics,
    /// HOTA and its parts.
    pub hota: HotaMetrics,
}

impl TrackingScores {
    fn new(name: String, num_gt_ids: u64, num_hyp_ids: u64, counts: TrackingCounts) -> Self {
        Self {
            name,
            num_gt_ids,
            num_hyp_ids,
            clear: counts.clear.metrics(),
            identity: counts.identity.metrics(),
            hota: counts.hota.metrics(),
            counts,
        }
    }
}

/// The full tracking report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackingReport {
    /// CLEAR / IDF1 match distance, metres.
    pub match_distance_m: f64,
    /// Distance at which the similarity reaches 0, metres.
    pub zero_distance_m: f64,
    /// The similarity and thresholds in words.
    pub similarity: String,
    /// How undefined values are shown.
    pub undefined: String,
    /// One entry per sequence, in input order.
    pub sequences: Vec<TrackingScores>,
    /// All sequences, counts summed.
    pub combined: TrackingScores,
}

/// Scores every sequence with CLEAR MOT, identity and HOTA, and combines them.
pub fn score_tracking(seqs: &[TrackingSequence], cfg: &TrackingConfig) -> Result<TrackingReport> {
    cfg.validate()?;
    let mut sequences = Vec::with_capacity(seqs.len());
    let mut total = TrackingCounts::default();
    let (mut gt_ids, mut hyp_ids) = (0u64, 0u64);
    for seq in seqs {
        let p = prepare(seq, cfg)?;
        let counts = TrackingCounts {
            clear: clear_prepared(&p),
            identity: identity_prepared(&p),
            hota: hota_prepared(&p),
        };
        total += counts;
        gt_ids += p.num_gt_ids as u64;
        hyp_ids += p.num_hyp_ids as u64;
        sequences.push(TrackingScores::new(
            seq.name.clone(),
            p.num_gt_ids as u64,
            p.num_hyp_ids as u64,
            counts,
        ));
    }
    Ok(TrackingReport {
        match_distance_m: cfg.match_distance_m,
        zero_distance_m: cfg.zero_distance_m(),
        similarity: cfg.describe(),
        undefined: "null: the ratio's denominator is 0 (TrackEval would print 0)".into(),
        sequences,
        combined: TrackingScores::new("COMBINED".into(), gt_ids, hyp_ids, total),
    })
}

impl TrackingReport {
    /// Pretty-printed JSON.
    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string_pretty(self)?)
    }

    /// One CSV row per sequence plus `COMBINED`; undefined ratios are empty cells.
    pub fn to_csv(&self) -> Result<String> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record([
            "sequence",
            "match_distance_m",
            "hota",
            "det_a",
            "ass_a",
            "loc_a",
            "mota",
            "moda",
            "motp_m",
            "motp_sim",
            "idf1",
            "idp",
            "idr",
            "tp",
            "fp",
            "fn",
            "idsw",
            "mt",
            "pt",
            "ml",
            "frag",
        ])?;
        let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
        for r in self.sequences.iter().chain(std::iter::once(&self.combined)) {
            let c = &r.counts.clear;
            let mut row = vec![r.name.clone(), self.match_distance_m.to_string()];
            row.extend(
                [
                    r.hota.hota,
                    r.hota.det_a,
                    r.hota.ass_a,
                    r.hota.loc_a,
                    r.clear.mota,
                    r.clear.moda,
                    r.clear.motp_m,
                    r.clear.motp_sim,
                    r.identity.idf1,
                    r.identity.idp,
                    r.identity.idr,
                ]
                .map(opt),
            );
            row.extend(
                [c.tp, c.fp, c.fn_, c.idsw, c.mt, c.pt, c.ml, c.frag].map(|n| n.to_string()),
            );
            w.write_record(&row)?;
        }
        let bytes = w.into_inner().map_err(|e| ScoreError::Csv(e.into_error().into()))?;
        Ok(String::from_utf8_lossy(&bytes).into_owned())
    }

    /// A Markdown table, one row per sequence and a combined row, percentages for ratios.
    pub fn to_markdown(&self) -> String {
        let pct = |v: Option<f64>| fmt_opt(v.map(|x| 100.0 * x), 2);
        let mut s = String::new();
        let _ = writeln!(s, "Tracking metrics: {}.\n", self.similarity);
        let _ = writeln!(
            s,
            "| sequence | HOTA | DetA | AssA | LocA | MOTA | MOTP (m) | IDF1 | IDP | IDR | TP | FP \
             | FN | IDSW | MT | PT | ML | Frag |"
        );
        let _ = writeln!(s, "|{}", " --- |".repeat(18));
        for r in self.sequences.iter().chain(std::iter::once(&self.combined)) {
            let c = &r.counts.clear;
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} \
                 | {} | {} |",
                r.name,
                pct(r.hota.hota),
                pct(r.hota.det_a),
                pct(r.hota.ass_a),
                pct(r.hota.loc_a),
                pct(r.clear.mota),
                fmt_opt(r.clear.motp_m, 3),
                pct(r.identity.idf1),
                pct(r.identity.idp),
                pct(r.identity.idr),
                c.tp,
                c.fp,
                c.fn_,
                c.idsw,
                c.mt,
                c.pt,
                c.ml,
                c.frag
            );
        }
        let _ = writeln!(s, "\nRatios in %; `undefined` = zero denominator.");
        s
    }
}
