//! The PeTra corridor protocol (Álvarez-Aparicio et al., Section 2.9, Tables 1-3, Figures 4-5).
//!
//! Per recording: the people present, those correctly detected (a detection within 0.30 m of a
//! ground-truth person, one-to-one), those not detected, and the wrong detections. Summed over
//! the recordings they give the confusion matrix:
//!
//! | actual \ predicted | no people | people |
//! | --- | --- | --- |
//! | no people | TN | FP |
//! | people | FN | TP |
//!
//! - TP = people correctly detected, FN = people not detected (both only in recordings with
//!   people).
//! - FP = wrong detections in *every* recording. The paper's Table 2 shows it: all 8 empty
//!   recordings are clean (TN = 8) yet FP = 3, so wrong detections in recordings with people
//!   count too.
//! - TN = recordings without people in which nothing is detected (one per recording: "the
//!   number of cases where PeTra does not detect any people and actually there are no people").
//!
//! KPIs are equations 1-5 (Sen, Spe, Pre, Acc, MCC) plus NPV = TN / (TN + FN) and the normalised
//! MCC (MCC + 1) / 2. The paper's Table 3 swaps Sen and Pre and prints NPV under "Spe"; its
//! "+65.97 % MCC" compares normalised MCC (see the tests in `petra_tests.rs`).
//!
//! Matching: [`PetraMatching::Optimal`] (default) is a one-to-one Hungarian assignment that
//! maximises the number of correct detections; [`PetraMatching::FirstInListOrder`] is the
//! original's rule: each detection, in its order, takes the first ground-truth point in list
//! order within the radius (that no earlier detection took), even when a nearer one exists.
//!
//! ```
//! use scanbench::score::petra::{PetraConfig, PetraRecording, score_petra};
//! use scanbench_types::Point2;
//! let recs = vec![
//!     PetraRecording { name: "1".into(), people: vec![Point2::new(1.0, 0.0)],
//!                      detections: vec![Point2::new(1.1, 0.0), Point2::new(3.0, 0.0)] },
//!     PetraRecording { name: "18".into(), people: vec![], detections: vec![] },
//! ];
//! let r = score_petra(&recs, &PetraConfig::default()).unwrap();
//! assert_eq!((r.confusion.tp, r.confusion.fp, r.confusion.fn_, r.confusion.tn), (1, 1, 0, 1));
//! assert_eq!(r.kpis.acc, Some(2.0 / 3.0));
//! ```

use super::error::{Result, ScoreError, finite};
use super::ratio::{fmt_opt, ratio};
use scanbench_types::Point2;
use scanbench_types::assign::{CostMatrix, assign};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// How detections are credited to ground-truth people.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PetraMatching {
    /// The original's rule: first free ground-truth point in list order within the radius.
    FirstInListOrder,
    /// One-to-one assignment maximising correct detections (then the least total distance).
    #[default]
    Optimal,
}

/// Protocol settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PetraConfig {
    /// A detection is correct within this distance of a person, metres (paper: 0.30).
    pub radius_m: f64,
    /// Matching rule.
    pub matching: PetraMatching,
}

impl Default for PetraConfig {
    fn default() -> Self {
        Self { radius_m: 0.30, matching: PetraMatching::Optimal }
    }
}

/// One recording: where the people stood and what the system reported (e.g. the people it
/// tracks at the end of the recording), both in the same frame, metres.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PetraRecording {
    /// Recording name (e.g. the rosbag number).
    pub name: String,
    /// Ground-truth positions of the people present.
    pub people: Vec<Point2>,
    /// Detected people.
    pub detections: Vec<Point2>,
}

/// The per-recording counts of the paper's Figures 4-5.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RecordingCounts {
    /// Recording name.
    pub name: String,
    /// Actual people.
    pub present: u64,
    /// People detected (all detections).
    pub detected: u64,
    /// People correctly detected.
    pub correct: u64,
    /// People not detected.
    pub not_detected: u64,
    /// People wrongly detected.
    pub wrong: u64,
}

/// The confusion matrix of Tables 1-2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ConfusionMatrix {
    /// People correctly detected.
    pub tp: u64,
    /// Wrong detections.
    pub fp: u64,
    /// People not detected.
    pub fn_: u64,
    /// Empty recordings with no detection.
    pub tn: u64,
}

/// The KPIs, each `None` when its denominator is 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PetraKpis {
    /// Sensitivity, eq. 1: TP / (TP + FN).
    pub sen: Option<f64>,
    /// Specificity, eq. 2: TN / (TN + FP).
    pub spe: Option<f64>,
    /// Precision, eq. 3: TP / (TP + FP).
    pub pre: Option<f64>,
    /// Accuracy, eq. 4: (TP + TN) / (TP + FN + TN + FP).
    pub acc: Option<f64>,
    /// Matthews correlation coefficient, eq. 5.
    pub mcc: Option<f64>,
    /// Negative predictive value TN / (TN + FN) (what Table 3 prints as "Spe").
    pub npv: Option<f64>,
    /// (MCC + 1) / 2, in [0, 1].
    pub mcc_normalised: Option<f64>,
}

impl ConfusionMatrix {
    /// Table layout: rows actual (no people, people), columns predicted (no people, people).
    pub fn table(&self) -> [[u64; 2]; 2] {
        [[self.tn, self.fp], [self.fn_, self.tp]]
    }
    /// Equations 1-5, NPV and normalised MCC.
    pub fn kpis(&self) -> PetraKpis {
        let (tp, fp, fn_, tn) = (self.tp as f64, self.fp as f64, self.fn_ as f64, self.tn as f64);
        let mcc_den = ((tp + fn_) * (tp + fp) * (tn + fn_) * (tn + fp)).sqrt();
        let mcc = ratio(tp * tn - fn_ * fp, mcc_den);
        PetraKpis {
            sen: ratio(tp, tp + fn_),
            spe: ratio(tn, tn + fp),
            pre: ratio(tp, tp + fp),
            acc: ratio(tp + tn, tp + fn_ + tn + fp),
            mcc,
            npv: ratio(tn, tn + fn_),
            mcc_normalised: mcc.map(|m| (m + 1.0) / 2.0),
        }
    }
}

/// Counts, confusion matrix and KPIs of a set of recordings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PetraReport {
    /// The settings used.
    pub config: PetraConfig,
    /// Per recording, in input order.
    pub recordings: Vec<RecordingCounts>,
    /// Summed over the recordings.
    pub confusion: ConfusionMatrix,
    /// From the confusion matrix.
    pub kpis: PetraKpis,
}

/// How many of `detections` are correct under the matching rule.
fn correct_detections(people: &[Point2], detections: &[Point2], cfg: &PetraConfig) -> u64 {
    match cfg.matching {
        PetraMatching::Optimal => {
            let costs = CostMatrix::from_fn(detections.len(), people.len(), |d, p| {
                detections[d].dist(people[p])
            });
            assign(&costs, cfg.radius_m).expect("radius validated").len() as u64
        }
        PetraMatching::FirstInListOrder => {
            let mut taken = vec![false; people.len()];
            let mut correct = 0;
            for d in detections {
                let first =
                    (0..people.len()).find(|&p| !taken[p] && d.dist(people[p]) <= cfg.radius_m);
                if let Some(p) = first {
                    taken[p] = true;
                    correct += 1;
                }
            }
            correct
        }
    }
}

/// Scores recordings under the PeTra protocol.
pub fn score_petra(recordings: &[PetraRecording], cfg: &PetraConfig) -> Result<PetraReport> {
    if !(cfg.radius_m.is_finite() && cfg.radius_m >= 0.0) {
        return Err(ScoreError::InvalidConfig {
            field: "radius_m",
            value: cfg.radius_m,
            reason: "must be finite and >= 0",
        });
    }
    let mut confusion = ConfusionMatrix::default();
    let mut counts = Vec::with_capacity(recordings.len());
    for rec in recordings {
        for (what, pts) in [("person", &rec.people), ("detection", &rec.detections)] {
            for (i, p) in pts.iter().enumerate() {
                let ctx = || format!("recording '{}' {what} {i}", rec.name);
                finite("x_m", p.x, ctx)?;
                finite("y_m", p.y, ctx)?;
            }
        }
        let correct = correct_detections(&rec.people, &rec.detections, cfg);
        let c = RecordingCounts {
            name: rec.name.clone(),
            present: rec.people.len() as u64,
            detected: rec.detections.len() as u64,
            correct,
            not_detected: rec.people.len() as u64 - correct,
            wrong: rec.detections.len() as u64 - correct,
        };
        confusion.tp += c.correct;
        confusion.fn_ += c.not_detected;
        confusion.fp += c.wrong;
        if c.present == 0 && c.detected == 0 {
            confusion.tn += 1;
        }
        counts.push(c);
    }
    Ok(PetraReport { config: *cfg, recordings: counts, kpis: confusion.kpis(), confusion })
}

impl PetraReport {
    /// The per-recording counts as CSV (`recording,present,detected,correct,not_detected,wrong`).
    pub fn recordings_csv(&self) -> Result<String> {
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in &self.recordings {
            w.serialize(r)?;
        }
        let bytes = w.into_inner().map_err(|e| ScoreError::Csv(e.into_error().into()))?;
        Ok(String::from_utf8_lossy(&bytes).into_owned())
    }

    /// A Markdown summary: settings, confusion matrix (Tables 1-2 layout) and KPIs.
    pub fn to_markdown(&self) -> String {
        let c = &self.confusion;
        let k = &self.kpis;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "PeTra protocol: correct within {} m, matching {:?}, {} recordings.\n",
            self.config.radius_m,
            self.config.matching,
            self.recordings.len()
        );
        let _ = writeln!(s, "| actual \\ predicted | no people | people |\n| --- | --- | --- |");
        let _ =
            writeln!(s, "| no people | {} | {} |\n| people | {} | {} |\n", c.tn, c.fp, c.fn_, c.tp);
        let _ = writeln!(s, "| Sen | Spe | Pre | Acc | MCC | NPV | (MCC+1)/2 |");
        let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- |");
        let v = [k.sen, k.spe, k.pre, k.acc, k.mcc, k.npv, k.mcc_normalised];
        let cells: Vec<String> = v.iter().map(|x| fmt_opt(*x, 4)).collect();
        let _ = writeln!(s, "| {} |", cells.join(" | "));
        s
    }
}

#[cfg(test)]
#[path = "petra_tests.rs"]
mod tests;
