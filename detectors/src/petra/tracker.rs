//! PeTra's people tracker: one constant-velocity Kalman filter per person; a detection joins the
//! nearest unassigned prediction within 0.50 m, else starts a new track; PeTra's unpaired legs
//! may also update a track nobody else claimed; tracks unseen for 30 s are dropped.
//!
//! Differences from the original, by design: noise is explicit in metres and seconds and the
//! time step is the real one (the original used OpenCV's default noise on millimetres with one
//! step per frame, and corrected every filter a second time with its last position each frame);
//! a track created in this frame cannot absorb another detection of the same frame; an unpaired
//! leg never starts a track (as in the original) and the original's skipping of the leg after
//! a matched one is not reproduced.

use super::error::{PetraError, Result, require_positive};
use super::kalman::ConstantVelocityKf;
use scanbench_types::{Detection, Point2, Track};
use serde::{Deserialize, Serialize};

/// Order in which detections claim tracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Association {
    /// PeTra: each detection in input order takes its nearest unassigned prediction.
    DetectionOrder,
    /// Corrected default: all detection–prediction pairs inside the gate, closest first, so the
    /// result does not depend on the input order.
    ClosestFirst,
}

/// Tracker parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackerConfig {
    /// A detection joins a prediction closer than this, metres (PeTra: 0.50).
    pub gate_m: f64,
    /// A track not updated for longer than this is dropped, seconds (PeTra: 30).
    pub timeout_s: f64,
    /// White-acceleration spectral density, m²/s³ (walking people: about 1).
    pub accel_psd_m2ps3: f64,
    /// Standard deviation of a detected position, metres.
    pub measurement_sigma_m: f64,
    /// Standard deviation of a new track's velocity, m/s.
    pub initial_velocity_sigma_mps: f64,
    /// Association order.
    pub association: Association,
    /// Let unpaired legs update unclaimed tracks (PeTra does: one visible leg keeps a person).
    pub use_unpaired_legs: bool,
}

impl TrackerConfig {
    /// PeTra's association and gates, with explicit noise.
    pub const fn original() -> Self {
        Self {
            gate_m: 0.50,
            timeout_s: 30.0,
            accel_psd_m2ps3: 1.0,
            measurement_sigma_m: 0.05,
            initial_velocity_sigma_mps: 1.0,
            association: Association::DetectionOrder,
            use_unpaired_legs: true,
        }
    }
    /// The corrected default (order-independent association).
    pub const fn corrected() -> Self {
        Self { association: Association::ClosestFirst, ..Self::original() }
    }

    /// Checks every number.
    pub fn validate(&self) -> Result<()> {
        require_positive("gate_m", self.gate_m)?;
        require_positive("timeout_s", self.timeout_s)?;
        require_positive("accel_psd_m2ps3", self.accel_psd_m2ps3)?;
        require_positive("measurement_sigma_m", self.measurement_sigma_m)?;
        require_positive("initial_velocity_sigma_mps", self.initial_velocity_sigma_mps)
    }
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self::corrected()
    }
}

#[derive(Debug, Clone)]
struct TrackState {
    id: u64,
    kf: ConstantVelocityKf,
    last_seen_s: f64,
    score: f32,
}

impl TrackState {
    fn output(&self) -> Track {
        let (p, v) = (self.kf.position(), self.kf.velocity());
        Track { id: self.id, x_m: p.x, y_m: p.y, vx_mps: v.x, vy_mps: v.y, score: self.score }
    }
}

/// Multi-person tracker; feed it one frame at a time with non-decreasing stamps.
#[derive(Debug, Clone)]
pub struct Tracker {
    cfg: TrackerConfig,
    tracks: Vec<TrackState>,
    next_id: u64,
    last_stamp_s: Option<f64>,
}

impl Tracker {
    /// An empty tracker.
    pub fn new(cfg: TrackerConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(Self { cfg, tracks: Vec::new(), next_id: 0, last_stamp_s: None })
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.cfg
    }

    /// Forgets every track (ids restart at 0), as PeTra's `restart` topic.
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.next_id = 0;
        self.last_stamp_s = None;
    }

    /// Every live track (seen within the timeout), by id, at the last update's time.
    pub fn live_tracks(&self) -> Vec<Track> {
        let mut out: Vec<Track> = self.tracks.iter().map(TrackState::output).collect();
        out.sort_by_key(|t| t.id);
        out
    }

    /// One frame: predicts every track to `stamp_s`, associates `people` (then, if enabled,
    /// `unpaired_legs`), starts tracks for unmatched people, drops timed-out tracks, and returns
    /// the tracks updated in this frame, by id.
    pub fn update(
        &mut self,
        stamp_s: f64,
        people: &[Detection],
        unpaired_legs: &[Detection],
    ) -> Result<Vec<Track>> {
        let previous_s = self.last_stamp_s.unwrap_or(f64::NEG_INFINITY);
        if !stamp_s.is_finite() || stamp_s < previous_s {
            return Err(PetraError::BadStamp { previous_s, now_s: stamp_s });
        }
        check_finite("person", people)?;
        check_finite("unpaired leg", unpaired_legs)?;
        let dt = if self.last_stamp_s.is_some() { stamp_s - previous_s } else { 0.0 };
        for t in &mut self.tracks {
            t.kf.predict(dt, self.cfg.accel_psd_m2ps3);
        }
        self.last_stamp_s = Some(stamp_s);

        let n_old = self.tracks.len();
        let mut claimed = vec![false; n_old];
        let matches = self.associate(people, &claimed);
        let mut person_matched = vec![false; people.len()];
        for &(d, t) in &matches {
            claimed[t] = true;
            person_matched[d] = true;
            self.correct(t, &people[d], stamp_s);
        }
        if self.cfg.use_unpaired_legs {
            for (d, t) in self.associate(unpaired_legs, &claimed) {
                claimed[t] = true;
                self.correct(t, &unpaired_legs[d], stamp_s);
            }
        }
        for (det, _) in people.iter().zip(&person_matched).filter(|(_, m)| !**m) {
            let kf = ConstantVelocityKf::new(
                Point2::new(det.x_m, det.y_m),
                self.cfg.measurement_sigma_m,
                self.cfg.initial_velocity_sigma_mps,
            );
            self.tracks.push(TrackState {
                id: self.next_id,
                kf,
                last_seen_s: stamp_s,
                score: det.score,
            });
            claimed.push(true);
            self.next_id += 1;
        }
        let timeout = self.cfg.timeout_s;
        let mut out: Vec<Track> = self
            .tracks
            .iter()
            .zip(&claimed)
            .filter(|(_, c)| **c)
            .map(|(t, _)| t.output())
            .collect();
        self.tracks.retain(|t| stamp_s - t.last_seen_s <= timeout);
        out.sort_by_key(|t| t.id);
        Ok(out)
    }

    fn correct(&mut self, t: usize, det: &Detection, stamp_s: f64) {
        let track = &mut self.tracks[t];
        track.kf.update(Point2::new(det.x_m, det.y_m), self.cfg.measurement_sigma_m);
        track.last_seen_s = stamp_s;
        track.score = det.score;
    }

    /// `(detection, track)` matches inside the gate among tracks not yet `claimed`.
    fn associate(&self, dets: &[Detection], claimed: &[bool]) -> Vec<(usize, usize)> {
        let dist = |d: &Detection, t: &TrackState| t.kf.position().dist(Point2::new(d.x_m, d.y_m));
        let mut taken = claimed.to_vec();
        let mut out = Vec::new();
        match self.cfg.association {
            Association::DetectionOrder => {
                for (di, d) in dets.iter().enumerate() {
                    let best = (0..claimed.len())
                        .filter(|&ti| !taken[ti])
                        .map(|ti| (dist(d, &self.tracks[ti]), ti))
                        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    if let Some((dm, ti)) = best
                        && dm < self.cfg.gate_m
                    {
                        taken[ti] = true;
                        out.push((di, ti));
                    }
                }
            }
            Association::ClosestFirst => {
                let mut pairs = Vec::new();
                for (di, d) in dets.iter().enumerate() {
                    for ti in (0..claimed.len()).filter(|&ti| !taken[ti]) {
                        let dm = dist(d, &self.tracks[ti]);
                        if dm < self.cfg.gate_m {
                            pairs.push((dm, di, ti));
                        }
                    }
                }
                pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
                let mut det_used = vec![false; dets.len()];
                for (_, di, ti) in pairs {
                    if !det_used[di] && !taken[ti] {
                        det_used[di] = true;
                        taken[ti] = true;
                        out.push((di, ti));
                    }
                }
            }
        }
        out
    }
}

fn check_finite(what: &'static str, dets: &[Detection]) -> Result<()> {
    match dets.iter().position(|d| !(d.x_m.is_finite() && d.y_m.is_finite())) {
        Some(index) => Err(PetraError::NonFiniteDetection { what, index }),
        None => Ok(()),
    }
}
