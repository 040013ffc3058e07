//! People-detection average precision against exact ground truth.
//!
//! **DROW / DR-SPAAM style** ([`detection_ap`]): in every frame, the scored detections are
//! matched one-to-one to the *visible* ground-truth people by a Hungarian assignment on distance
//! (as many pairs within the radius as possible, then the least total distance). Matched
//! detections are TP, the others FP; a detection left over that lies within the radius of an
//! *invisible* person (again one-to-one) is ignored, neither TP nor FP, so detecting a barely
//! visible person is never punished. The matching is done once per frame over all detections
//! (as DROW's evaluation does), then the precision-recall curve is swept over every score
//! threshold; AP is the area under it by the trapezoid rule, plus peak F1 and the EER.
//!
//! **11-point interpolated AP, greedy matching** ([`detection_ap_11_point_greedy`]), PASCAL VOC
//! 2007 style, as other benchmarks report it: detections of all frames in descending score; each
//! takes the nearest ground-truth person of its frame; within the radius and not yet taken it is
//! a TP, already taken an FP, an invisible person makes it ignored (VOC's "difficult"), beyond
//! the radius an FP.
//!
//! Visibility comes from the simulator's per-beam labels: a person is visible when at least
//! [`ApConfig::min_visible_beams`] beams (default 5: about one leg at 5 m for the URG-04LX's
//! 0.35° step) hit one of their legs ([`people_with_visibility`]).

use super::error::{Result, finite};
use super::pr::{Outcome, PrCurve};
use scanbench_types::assign::{CostMatrix, assign};
use scanbench_types::{Detection, Point2, ScanTruth};
use serde::{Deserialize, Serialize};

/// A ground-truth person in one frame, with how many beams hit their legs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PersonTruth {
    /// Scenario person id.
    pub person: u32,
    /// Position, metres, in the same frame as the detections.
    pub position: Point2,
    /// Beams of the scan that hit one of this person's legs.
    pub leg_beams: usize,
}

/// Ground-truth people with their leg-beam counts from the scan's per-beam truth.
pub fn people_with_visibility(people: &[(u32, Point2)], truth: &ScanTruth) -> Vec<PersonTruth> {
    people
        .iter()
        .map(|&(person, position)| PersonTruth {
            person,
            position,
            leg_beams: truth.beams_on_person(person).count(),
        })
        .collect()
}

/// One scored frame: the people that are there and the detector's output.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ApFrame {
    /// Ground-truth people.
    pub people: Vec<PersonTruth>,
    /// Scored detections.
    pub detections: Vec<Detection>,
}

/// Detection-AP settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ApConfig {
    /// Match radii, metres (default 0.3 and 0.5, as DROW / DR-SPAAM report).
    pub radii_m: Vec<f64>,
    /// A person is scored when at least this many beams hit their legs (default 5).
    pub min_visible_beams: usize,
}

impl Default for ApConfig {
    fn default() -> Self {
        Self { radii_m: vec![0.3, 0.5], min_visible_beams: 5 }
    }
}

/// Detection AP at one radius.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ApResult {
    /// How detections were matched and AP computed.
    pub method: String,
    /// Match radius, metres.
    pub radius_m: f64,
    /// Minimum leg beams for a person to count.
    pub min_visible_beams: usize,
    /// Visible people (the recall denominator).
    pub num_visible: u64,
    /// People present but not visible.
    pub num_invisible: u64,
    /// Detections in all frames.
    pub num_detections: u64,
    /// Detections ignored because they matched an invisible person.
    pub num_ignored: u64,
    /// The area under the curve (trapezoid) or the 11-point AP, by `method`.
    pub ap: Option<f64>,
    /// Best F1 over thresholds.
    pub peak_f1: Option<f64>,
    /// Threshold of the best F1 (`None`: accepting nothing is best).
    pub peak_f1_threshold: Option<f32>,
    /// Equal error rate (DROW's definition).
    pub eer: Option<f64>,
    /// The curve.
    pub curve: PrCurve,
}

fn validate(frames: &[ApFrame], cfg: &ApConfig) -> Result<()> {
    for &r in &cfg.radii_m {
        if !(r.is_finite() && r > 0.0) {
            return Err(super::ScoreError::InvalidConfig {
                field: "radii_m",
                value: r,
                reason: "every radius must be finite and > 0",
            });
        }
    }
    for (t, f) in frames.iter().enumerate() {
        for (i, p) in f.people.iter().enumerate() {
            let ctx = || format!("frame {t} person {i} (id {})", p.person);
            finite("person x_m", p.position.x, ctx)?;
            finite("person y_m", p.position.y, ctx)?;
        }
        for (i, d) in f.detections.iter().enumerate() {
            let ctx = || format!("frame {t} detection {i}");
            finite("detection x_m", d.x_m, ctx)?;
            finite("detection y_m", d.y_m, ctx)?;
            finite("detection score", f64::from(d.score), ctx)?;
        }
    }
    Ok(())
}

fn det_point(d: &Detection) -> Point2 {
    Point2::new(d.x_m, d.y_m)
}

/// Hungarian matching of `dets` (indices into `frame.detections`) to `people` within `radius_m`;
/// returns the matched detection indices.
fn match_within(frame: &ApFrame, dets: &[usize], people: &[usize], radius_m: f64) -> Vec<usize> {
    let costs = CostMatrix::from_fn(dets.len(), people.len(), |r, c| {
        det_point(&frame.detections[dets[r]]).dist(frame.people[people[c]].position)
    });
    let a = assign(&costs, radius_m).expect("radius validated finite");
    a.pairs().iter().map(|&(r, _)| dets[r]).collect()
}

/// DROW / DR-SPAAM detection AP (Hungarian per frame, trapezoid area), one result per radius.
pub fn detection_ap(frames: &[ApFrame], cfg: &ApConfig) -> Result<Vec<ApResult>> {
    validate(frames, cfg)?;
    let mut out = Vec::new();
    for &radius_m in &cfg.radii_m {
        let mut scored = Vec::new();
        let (mut num_visible, mut num_invisible, mut num_ignored) = (0u64, 0u64, 0u64);
        for f in frames {
            let (visible, invisible): (Vec<usize>, Vec<usize>) =
                (0..f.people.len()).partition(|&i| f.people[i].leg_beams >= cfg.min_visible_beams);
            num_visible += visible.len() as u64;
            num_invisible += invisible.len() as u64;
            let all: Vec<usize> = (0..f.detections.len()).collect();
            let mut outcome: Vec<Option<Outcome>> = vec![Some(Outcome::Fp); all.len()];
            for d in match_within(f, &all, &visible, radius_m) {
                outcome[d] = Some(Outcome::Tp);
            }
            let rest: Vec<usize> =
                all.into_iter().filter(|&d| outcome[d] != Some(Outcome::Tp)).collect();
            for d in match_within(f, &rest, &invisible, radius_m) {
                outcome[d] = None;
                num_ignored += 1;
            }
            for (d, o) in outcome.into_iter().enumerate() {
                if let Some(o) = o {
                    scored.push((f.detections[d].score, o));
                }
            }
        }
        let curve = PrCurve::from_outcomes(scored, num_visible);
        let f1 = curve.peak_f1();
        out.push(ApResult {
            method: "DROW/DR-SPAAM: Hungarian matching per frame, PR area by trapezoid".into(),
            radius_m,
            min_visible_beams: cfg.min_visible_beams,
            num_visible,
            num_invisible,
            num_detections: frames.iter().map(|f| f.detections.len() as u64).sum(),
            num_ignored,
            ap: curve.ap_trapezoid(),
            peak_f1: f1.map(|f| f.0),
            peak_f1_threshold: f1.and_then(|f| f.1),
            eer: curve.eer(),
            curve,
        });
    }
    Ok(out)
}

/// VOC 2007 11-point interpolated AP with greedy matching (see the module docs), one result per
/// radius. Ties in score are taken in frame order, then detection order.
pub fn detection_ap_11_point_greedy(frames: &[ApFrame], cfg: &ApConfig) -> Result<Vec<ApResult>> {
    validate(frames, cfg)?;
    let mut order: Vec<(usize, usize)> = frames
        .iter()
        .enumerate()
        .flat_map(|(t, f)| (0..f.detections.len()).map(move |i| (t, i)))
        .collect();
    order.sort_by(|a, b| {
        let (sa, sb) = (frames[a.0].detections[a.1].score, frames[b.0].detections[b.1].score);
        sb.total_cmp(&sa).then(a.cmp(b))
    });
    let mut out = Vec::new();
    for &radius_m in &cfg.radii_m {
        let mut taken: Vec<Vec<bool>> =
            frames.iter().map(|f| vec![false; f.people.len()]).collect();
        let (mut scored, mut num_ignored) = (Vec::new(), 0u64);
        for &(t, i) in &order {
            let f = &frames[t];
            let d = &f.detections[i];
            let nearest = f
                .people
                .iter()
                .enumerate()
                .map(|(j, p)| (j, p.position.dist(det_point(d))))
                .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            let outcome = match nearest {
                Some((j, dist)) if dist <= radius_m => {
                    if f.people[j].leg_beams < cfg.min_visible_beams {
                        None
                    } else if taken[t][j] {
                        Some(Outcome::Fp)
                    } else {
                        taken[t][j] = true;
                        Some(Outcome::Tp)
                    }
                }
                _ => Some(Outcome::Fp),
            };
            match outcome {
                Some(o) => scored.push((d.score, o)),
                None => num_ignored += 1,
            }
        }
        let count = |vis: bool| {
            frames
                .iter()
                .flat_map(|f| &f.people)
                .filter(|p| (p.leg_beams >= cfg.min_visible_beams) == vis)
                .count() as u64
        };
        let curve = PrCurve::from_outcomes(scored, count(true));
        let f1 = curve.peak_f1();
        out.push(ApResult {
            method: "VOC2007 11-point interpolated AP, greedy matching by descending score".into(),
            radius_m,
            min_visible_beams: cfg.min_visible_beams,
            num_visible: count(true),
            num_invisible: count(false),
            num_detections: order.len() as u64,
            num_ignored,
            ap: curve.ap_11_point(),
            peak_f1: f1.map(|f| f.0),
            peak_f1_threshold: f1.and_then(|f| f.1),
            eer: curve.eer(),
            curve,
        });
    }
    Ok(out)
}

#[cfg(test)]
#[path = "ap_tests.rs"]
mod tests;
