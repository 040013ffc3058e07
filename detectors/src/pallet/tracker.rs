//! The thesis' pallet tracker: one constant-velocity Kalman filter per track on the box centre
//! in image space, Hungarian assignment on `1 − IoU` (costs above 0.9 are no match), box size
//! averaged over the last 4 matched boxes, and confidence from the last `time_window` frames.
//!
//! Track management (EmaroLab/PDT): a track is deleted when
//! `(age <= age_thresh && visibility <= vis_thresh) || max <= 0.6 || mean <= min_confidence`,
//! and shown (confirmed) when `(age > age_thresh && max > 0.6) || age > 5`, where `max` and
//! `mean` are over the detection scores of the window (a miss scores 0) and visibility is the
//! share of its frames in which the track was detected.

use super::boxes::{PxBox, ScoredBox};
use nalgebra::{Matrix2, Matrix2x4, Matrix4, Vector2, Vector4};
use scanbench_types::assign::{CostMatrix, assign};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Tracker parameters (defaults: the thesis').
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerConfig {
    /// `ageThresh`, frames.
    pub age_thresh: u32,
    /// `timeWindowSize`, frames.
    pub time_window: usize,
    /// `MinConfidenceThresh`.
    pub min_confidence: f64,
    /// `visThresh`.
    pub vis_thresh: f64,
    /// Threshold on the window's maximum score (0.6 in both rules).
    pub max_score_thresh: f64,
    /// Shown anyway after this many frames.
    pub show_age: u32,
    /// Boxes averaged for the size.
    pub size_window: usize,
    /// Costs `1 − IoU` above this are no match.
    pub max_cost: f64,
    /// Measurement noise of the centre, pixels (standard deviation).
    pub measurement_px: f64,
    /// Acceleration noise, pixels per frame² (standard deviation).
    pub accel_px: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            age_thresh: 10,
            time_window: 6,
            min_confidence: 0.35,
            vis_thresh: 0.6,
            max_score_thresh: 0.6,
            show_age: 5,
            size_window: 4,
            max_cost: 0.9,
            measurement_px: 3.0,
            accel_px: 1.0,
        }
    }
}

/// One track as the tracker reports it after a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackState {
    /// Track id (from 1, never reused).
    pub id: u64,
    /// Box: Kalman centre, averaged size.
    pub bbox: PxBox,
    /// Frames since creation (1 on its first frame).
    pub age: u32,
    /// Frames with a matched detection.
    pub visible: u32,
    /// Maximum score over the window.
    pub max_score: f64,
    /// Mean score over the window.
    pub mean_score: f64,
    /// Confirmed (shown).
    pub shown: bool,
    /// Matched a detection this frame.
    pub matched: bool,
}

#[derive(Debug, Clone)]
struct Track {
    id: u64,
    x: Vector4<f64>,
    p: Matrix4<f64>,
    sizes: VecDeque<(f64, f64)>,
    scores: VecDeque<f64>,
    age: u32,
    visible: u32,
    matched: bool,
}

impl Track {
    fn bbox(&self) -> PxBox {
        let n = self.sizes.len().max(1) as f64;
        let (w, h) = self.sizes.iter().fold((0.0, 0.0), |a, s| (a.0 + s.0, a.1 + s.1));
        PxBox::from_center(self.x[0], self.x[1], w / n, h / n)
    }
    fn max_score(&self) -> f64 {
        self.scores.iter().copied().fold(0.0, f64::max)
    }
    fn mean_score(&self) -> f64 {
        self.scores.iter().sum::<f64>() / self.scores.len().max(1) as f64
    }
}

/// Events of one step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepEvents {
    /// Ids of tracks created.
    pub created: Vec<u64>,
    /// Ids of tracks deleted.
    pub deleted: Vec<u64>,
    /// Ids of tracks shown for the first time.
    pub confirmed: Vec<u64>,
}

/// The multi-pallet tracker.
#[derive(Debug, Clone)]
pub struct PalletTracker {
    cfg: TrackerConfig,
    tracks: Vec<Track>,
    next_id: u64,
    ever_shown: Vec<u64>,
}

impl PalletTracker {
    /// An empty tracker.
    pub fn new(cfg: TrackerConfig) -> Self {
        Self { cfg, tracks: Vec::new(), next_id: 1, ever_shown: Vec::new() }
    }

    /// The live tracks.
    pub fn tracks(&self) -> Vec<TrackState> {
        self.tracks.iter().map(|t| self.state(t)).collect()
    }

    fn state(&self, t: &Track) -> TrackState {
        TrackState {
            id: t.id,
            bbox: t.bbox(),
            age: t.age,
            visible: t.visible,
            max_score: t.max_score(),
            mean_score: t.mean_score(),
            shown: self.is_shown(t),
            matched: t.matched,
        }
    }

    fn is_shown(&self, t: &Track) -> bool {
        (t.age > self.cfg.age_thresh && t.max_score() > self.cfg.max_score_thresh)
            || t.age > self.cfg.show_age
    }

    fn is_lost(&self, t: &Track) -> bool {
        let visibility = f64::from(t.visible) / f64::from(t.age.max(1));
        (t.age <= self.cfg.age_thresh && visibility <= self.cfg.vis_thresh)
            || t.max_score() <= self.cfg.max_score_thresh
            || t.mean_score() <= self.cfg.min_confidence
    }

    /// One frame: predict, assign, update, create, delete. Non-finite detections are ignored.
    pub fn step(&mut self, detections: &[ScoredBox]) -> StepEvents {
        let dets: Vec<ScoredBox> = detections
            .iter()
            .copied()
            .filter(|d| {
                let b = d.bbox;
                [b.x0, b.y0, b.x1, b.y1, d.score].iter().all(|v| v.is_finite()) && b.area() > 0.0
            })
            .collect();
        let f = Matrix4::new(
            1.0, 0.0, 1.0, 0.0, //
            0.0, 1.0, 0.0, 1.0, //
            0.0, 0.0, 1.0, 0.0, //
            0.0, 0.0, 0.0, 1.0,
        );
        let q = {
            let a2 = self.cfg.accel_px.powi(2);
            Matrix4::new(
                a2 / 4.0,
                0.0,
                a2 / 2.0,
                0.0, //
                0.0,
                a2 / 4.0,
                0.0,
                a2 / 2.0, //
                a2 / 2.0,
                0.0,
                a2,
                0.0, //
                0.0,
                a2 / 2.0,
                0.0,
                a2,
            )
        };
        for t in &mut self.tracks {
            t.x = f * t.x;
            t.p = f * t.p * f.transpose() + q;
            t.age += 1;
            t.matched = false;
        }
        let predicted: Vec<PxBox> = self.tracks.iter().map(Track::bbox).collect();
        let costs = CostMatrix::from_fn(self.tracks.len(), dets.len(), |r, c| {
            1.0 - predicted[r].iou(&dets[c].bbox)
        });
        let pairs =
            assign(&costs, self.cfg.max_cost).map(|a| a.pairs().to_vec()).unwrap_or_default();
        let h = Matrix2x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
        let r = Matrix2::identity() * self.cfg.measurement_px.powi(2);
        let mut det_used = vec![false; dets.len()];
        let mut track_hit = vec![false; self.tracks.len()];
        for &(ti, di) in &pairs {
            let (t, d) = (&mut self.tracks[ti], dets[di]);
            let (cx, cy) = d.bbox.center();
            let y = Vector2::new(cx, cy) - h * t.x;
            let s = h * t.p * h.transpose() + r;
            if let Some(s_inv) = s.try_inverse() {
                let k = t.p * h.transpose() * s_inv;
                t.x += k * y;
                t.p = (Matrix4::identity() - k * h) * t.p;
            }
            t.sizes.push_back((d.bbox.width(), d.bbox.height()));
            t.scores.push_back(d.score);
            t.visible += 1;
            t.matched = true;
            det_used[di] = true;
            track_hit[ti] = true;
        }
        for (t, hit) in self.tracks.iter_mut().zip(&track_hit) {
            if !hit {
                t.scores.push_back(0.0);
            }
            while t.sizes.len() > self.cfg.size_window {
                t.sizes.pop_front();
            }
            while t.scores.len() > self.cfg.time_window {
                t.scores.pop_front();
            }
        }
        let mut events = StepEvents::default();
        for (d, _) in dets.iter().zip(&det_used).filter(|(_, u)| !**u) {
            let (cx, cy) = d.bbox.center();
            let id = self.next_id;
            self.next_id += 1;
            let p = Matrix4::from_diagonal(&Vector4::new(
                self.cfg.measurement_px.powi(2),
                self.cfg.measurement_px.powi(2),
                100.0,
                100.0,
            ));
            self.tracks.push(Track {
                id,
                x: Vector4::new(cx, cy, 0.0, 0.0),
                p,
                sizes: VecDeque::from([(d.bbox.width(), d.bbox.height())]),
                scores: VecDeque::from([d.score]),
                age: 1,
                visible: 1,
                matched: true,
            });
            events.created.push(id);
        }
        let lost: Vec<u64> = self.tracks.iter().filter(|t| self.is_lost(t)).map(|t| t.id).collect();
        self.tracks.retain(|t| !lost.contains(&t.id));
        events.deleted = lost;
        for t in &self.tracks {
            if self.is_shown(t) && !self.ever_shown.contains(&t.id) {
                events.confirmed.push(t.id);
            }
        }
        self.ever_shown.extend(events.confirmed.iter().copied());
        events
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(cx: f64, score: f64) -> ScoredBox {
        ScoredBox { bbox: PxBox::from_center(cx, 100.0, 40.0, 16.0), score }
    }

    /// A scripted sequence: a steady pallet is confirmed at its 6th frame (age > 5) and
    /// survives a single miss; a one-frame phantom is deleted at once (visibility 1/2 after
    /// its first miss... and its low score); a weak track (scores 0.55) dies on max <= 0.6.
    #[test]
    fn confirmation_and_deletion_follow_the_thresholds() {
        let mut tr = PalletTracker::new(TrackerConfig::default());
        let mut confirmed_at = None;
        for frame in 1..=12u32 {
            let mut dets = vec![];
            if frame != 8 {
                dets.push(det(100.0 + f64::from(frame), 0.9));
            }
            if frame == 3 {
                dets.push(det(200.0, 0.9));
            }
            let ev = tr.step(&dets);
            if ev.confirmed.contains(&1) {
                confirmed_at = Some(frame);
            }
            if frame == 3 {
                assert_eq!(ev.created, vec![2]);
            }
            if frame == 4 {
                // The phantom missed once: age 2, visibility 1/2 <= 0.6 → deleted.
                assert_eq!(ev.deleted, vec![2]);
            }
        }
        assert_eq!(confirmed_at, Some(6));
        let live = tr.tracks();
        assert_eq!(live.len(), 1);
        assert!(live[0].shown && live[0].age == 12 && live[0].visible == 11);
        // The box follows the detections (centre moving 1 px a frame).
        assert!((live[0].bbox.center().0 - 112.0).abs() < 1.5, "{:?}", live[0].bbox);

        let mut weak = PalletTracker::new(TrackerConfig::default());
        let ev = weak.step(&[det(50.0, 0.55)]);
        assert_eq!(ev.created, vec![1]);
        assert_eq!(ev.deleted, vec![1], "max score 0.55 <= 0.6 deletes");
    }

    /// A confirmed track is deleted when its window's mean falls to 0.35 or below (misses
    /// score 0): with scores 0.9, after 4 misses of the 6-frame window the mean is 0.3.
    #[test]
    fn a_lost_pallet_is_deleted_by_its_mean_confidence() {
        let mut tr = PalletTracker::new(TrackerConfig::default());
        for _ in 0..12 {
            tr.step(&[det(100.0, 0.9)]);
        }
        let mut deleted_after = None;
        for miss in 1..=6 {
            if tr.step(&[]).deleted.contains(&1) {
                deleted_after = Some(miss);
                break;
            }
        }
        // Window after k misses: (6 − k) × 0.9 / 6; ≤ 0.35 first at k = 4 (0.3).
        assert_eq!(deleted_after, Some(4));
    }

    #[test]
    fn hungarian_keeps_two_pallets_apart() {
        let mut tr = PalletTracker::new(TrackerConfig::default());
        for frame in 0..8 {
            let x = f64::from(frame);
            // Listed in alternating order: assignment, not order, decides.
            let mut dets = vec![det(100.0 + x, 0.9), det(160.0 - x, 0.8)];
            if frame % 2 == 1 {
                dets.reverse();
            }
            tr.step(&dets);
        }
        let live = tr.tracks();
        assert_eq!(live.iter().map(|t| t.id).collect::<Vec<_>>(), vec![1, 2]);
        assert!((live[0].bbox.center().0 - 107.0).abs() < 1.5);
        assert!((live[1].bbox.center().0 - 153.0).abs() < 1.5);
        assert!(
            tr.step(&[ScoredBox { bbox: PxBox::new(f64::NAN, 0.0, 1.0, 1.0), score: 0.9 }])
                .created
                .is_empty()
        );
    }
}
