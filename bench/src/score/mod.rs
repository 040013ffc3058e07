//! Scoring against exact ground truth: one module per concept, shared by every experiment.
//!
//! | module | what it scores | reference it follows |
//! | --- | --- | --- |
//! | [`petra`] | per-recording people counts, confusion matrix, Sen/Spe/Pre/Acc/MCC (+ NPV, normalised MCC) | PeTra paper, eqs. 1-5, Tables 1-3 |
//! | [`ap`] | detection AP (Hungarian per frame, trapezoid), peak F1, EER; 11-point AP (greedy) | DROW / DR-SPAAM; PASCAL VOC 2007 |
//! | [`mot`] | CLEAR MOT: MOTA, MOTP (metres and similarity), IDSW, FP, FN, MT/PT/ML, Frag | TrackEval `clear.py` |
//! | [`identity`] | IDF1, IDP, IDR with the global optimal id assignment | TrackEval `identity.py` |
//! | [`hota`] | HOTA, DetA, AssA, LocA over α = 0.05 .. 0.95 | TrackEval `hota.py` |
//! | [`pallets`] | box AP at IoU 0.5 (pixels, no +1) and pallet pose error | VOC / COCO style |
//! | [`plot`] | PNG: per-recording bars (Figures 4-5), precision-recall curves | |
//! | [`report`] | every tracking metric per sequence and combined: JSON, Markdown, CSV | |
//! | [`motchallenge`] | `frame, id, x, y, score` text files, import and export | MOTChallenge layout, adapted to points |
//!
//! Conventions shared by all of them:
//! - Every ratio is computed from summed integer counts (or summed similarities), never by
//!   averaging per-sequence ratios: sequences and recordings are combined by adding their
//!   `*Counts` structs and recomputing.
//! - A ratio whose denominator is zero (0/0, or x/0) is **undefined**: it is `None` in Rust,
//!   `null` in JSON and `undefined` in Markdown. TrackEval reports 0 in those cases (it divides
//!   by `max(1, den)`); we do not, so "no data" is never mistaken for "scored 0".
//! - Tracking similarity between ground-plane points is TrackEval's Euclidean one,
//!   `max(0, 1 - d / zero_distance_m)`; CLEAR MOT and IDF1 match at similarity >= 0.5, i.e.
//!   within [`TrackingConfig::match_distance_m`] = `zero_distance_m / 2` (1 m by default,
//!   TrackEval's 2 m zero distance). Every report states the distance it used.

pub mod ap;
mod error;
pub mod hota;
pub mod identity;
pub mod mot;
pub mod motchallenge;
pub mod pallets;
pub mod petra;
pub mod plot;
mod pr;
mod ratio;
pub mod report;
mod tracking;

pub use error::{Result, ScoreError};
pub use pr::{PrCurve, PrPoint};
pub use ratio::ratio;
pub use tracking::{TrackedPoint, TrackingConfig, TrackingFrame, TrackingSequence};

#[cfg(test)]
mod tracking_tests;
