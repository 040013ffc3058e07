//! Running a people detector + tracker over recordings and scoring it three ways: the PeTra
//! protocol per recording, detection AP per frame, and tracking metrics per sequence.
//!
//! Detectors receive [`RobotView`]s only. Truth enters after detection, in [`evaluate`].

use super::data::{RecordingData, RobotView};
use crate::score::ap::{ApConfig, ApFrame, ApResult, PersonTruth, detection_ap};
use crate::score::petra::{
    PetraConfig as ProtocolConfig, PetraRecording, PetraReport, score_petra,
};
use crate::score::report::{TrackingReport, score_tracking};
use crate::score::{TrackedPoint, TrackingConfig, TrackingFrame, TrackingSequence};
use rayon::prelude::*;
use scanbench_detectors::nn::UNet;
use scanbench_detectors::petra::{
    GeometricLegDetector, PeopleFrame, PetraDetector, PostprocessConfig, ThresholdMode, Tracker,
    TrackerConfig, people_from_probabilities,
};
use scanbench_types::{Detection, Point2};
use std::collections::BTreeMap;

/// What a detector reports for one scan, in the laser frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Detected {
    /// Legs and people at the detector's operating point (fed to the tracker).
    pub frame: PeopleFrame,
    /// Scored people over a wider range of thresholds, for precision-recall curves.
    pub scored: Vec<Detection>,
}

/// A people detector as the experiment runs it: scans in, people (laser frame) out.
pub trait PeopleDetector: Clone + Send + Sync {
    /// One scan.
    fn detect(&mut self, view: &RobotView) -> anyhow::Result<Detected>;
}

/// PeTra with one of our U-Nets (or a published one).
#[derive(Debug, Clone)]
pub struct CnnDetector {
    /// The pipeline.
    pub petra: PetraDetector<UNet>,
    /// Post-processing for the scored (AP) output: the same with a low absolute threshold.
    pub scored_post: PostprocessConfig,
}

impl CnnDetector {
    /// PeTra on `petra`'s configuration; the scored output thresholds at probability 0.05.
    pub fn new(petra: PetraDetector<UNet>) -> Self {
        let mut scored_post = petra.config().postprocess;
        scored_post.threshold = ThresholdMode::Absolute { probability: 0.05 };
        Self { petra, scored_post }
    }
}

impl PeopleDetector for CnnDetector {
    fn detect(&mut self, view: &RobotView) -> anyhow::Result<Detected> {
        let out = self.petra.detect(&view.scan, None)?;
        let scored = match self.petra.config().postprocess.threshold {
            // The original's per-image normalisation has no absolute scale to sweep.
            ThresholdMode::PerImageMinMax { .. } => out.in_laser.person_detections(),
            ThresholdMode::Absolute { .. } => people_from_probabilities(
                &out.probabilities,
                &self.petra.config().occupancy,
                &self.scored_post,
            )?
            .person_detections(),
        };
        Ok(Detected { frame: out.in_laser, scored })
    }
}

impl PeopleDetector for GeometricLegDetector {
    fn detect(&mut self, view: &RobotView) -> anyhow::Result<Detected> {
        let frame = GeometricLegDetector::detect(self, &view.scan);
        let scored = frame.person_detections();
        Ok(Detected { frame, scored })
    }
}

/// Protocol settings of the evaluation.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EvalConfig {
    /// PeTra protocol (0.30 m, matching rule).
    pub protocol: ProtocolConfig,
    /// A track counts as a person PeTra reports for a recording when it was updated in at
    /// least this share of the recording's frames (its mean position is the report).
    pub min_track_share: f64,
    /// Detection AP settings.
    pub ap: ApConfig,
    /// Tracking metrics settings.
    pub tracking: TrackingConfig,
    /// PeTra's tracker.
    #[serde(skip)]
    pub tracker: TrackerConfig,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            protocol: ProtocolConfig::default(),
            min_track_share: 0.3,
            ap: ApConfig::default(),
            tracking: TrackingConfig::with_match_distance_m(0.5),
            tracker: TrackerConfig::default(),
        }
    }
}

/// Everything measured for one detector.
#[derive(Debug, Clone)]
pub struct EvalOutcome {
    /// Row name.
    pub name: String,
    /// PeTra protocol: per-recording counts, confusion matrix, KPIs.
    pub protocol: PetraReport,
    /// AP at each radius.
    pub ap: Vec<ApResult>,
    /// Tracking metrics.
    pub tracking: TrackingReport,
    /// Mean detected people per frame in the recordings with nobody in them.
    pub people_per_empty_frame: Option<f64>,
}

struct RecordingResult {
    protocol: PetraRecording,
    ap: Vec<ApFrame>,
    tracking: TrackingSequence,
    empty_frames: usize,
    empty_detections: usize,
}

/// Runs `detector` (a fresh copy per recording) with PeTra's tracker in the odom frame over
/// `recordings` and scores it.
pub fn evaluate<D: PeopleDetector>(
    name: &str,
    detector: &D,
    recordings: &[RecordingData],
    cfg: &EvalConfig,
) -> anyhow::Result<EvalOutcome> {
    let results: Vec<RecordingResult> = recordings
        .par_iter()
        .map(|rec| run_recording(detector.clone(), rec, cfg))
        .collect::<anyhow::Result<_>>()?;
    let protocol_in: Vec<PetraRecording> = results.iter().map(|r| r.protocol.clone()).collect();
    let ap_frames: Vec<ApFrame> = results.iter().flat_map(|r| r.ap.iter().cloned()).collect();
    let seqs: Vec<TrackingSequence> = results.iter().map(|r| r.tracking.clone()).collect();
    let empty_frames: usize = results.iter().map(|r| r.empty_frames).sum();
    let empty_dets: usize = results.iter().map(|r| r.empty_detections).sum();
    Ok(EvalOutcome {
        name: name.to_string(),
        protocol: score_petra(&protocol_in, &cfg.protocol)?,
        ap: detection_ap(&ap_frames, &cfg.ap)?,
        tracking: score_tracking(&seqs, &cfg.tracking)?,
        people_per_empty_frame: (empty_frames > 0).then(|| empty_dets as f64 / empty_frames as f64),
    })
}

fn run_recording<D: PeopleDetector>(
    mut detector: D,
    rec: &RecordingData,
    cfg: &EvalConfig,
) -> anyhow::Result<RecordingResult> {
    let mut tracker = Tracker::new(cfg.tracker)?;
    let mut ap = Vec::with_capacity(rec.frames.len());
    let mut frames = Vec::with_capacity(rec.frames.len());
    let mut per_track: BTreeMap<u64, (usize, Point2)> = BTreeMap::new();
    let (mut empty_frames, mut empty_detections) = (0, 0);
    for f in &rec.frames {
        // The robot's side: detection and tracking see the scan and odometry only.
        let view = &f.robot;
        let det = detector.detect(view)?;
        let in_odom = det.frame.transformed(&view.laser_in_odom);
        let tracks = tracker.update(
            view.scan.stamp_s,
            &in_odom.person_detections(),
            &in_odom.unpaired_leg_detections(),
        )?;
        for t in &tracks {
            let e = per_track.entry(t.id).or_insert((0, Point2::default()));
            e.0 += 1;
            e.1 = e.1 + Point2::new(t.x_m, t.y_m);
        }
        // The scoring side: truth is read only from here on.
        let people = &f.truth.people;
        if people.is_empty() {
            empty_frames += 1;
            empty_detections += in_odom.people.len();
        }
        let scored = det
            .scored
            .iter()
            .map(|d| {
                let p = view.laser_in_odom.transform_point(Point2::new(d.x_m, d.y_m));
                Detection { x_m: p.x, y_m: p.y, score: d.score }
            })
            .collect();
        ap.push(ApFrame {
            people: people
                .iter()
                .map(|p| PersonTruth { person: p.id, position: p.in_odom, leg_beams: p.leg_beams })
                .collect(),
            detections: scored,
        });
        frames.push(TrackingFrame {
            gt: people
                .iter()
                .filter(|p| p.leg_beams >= cfg.ap.min_visible_beams)
                .map(|p| TrackedPoint { id: u64::from(p.id), position: p.in_odom })
                .collect(),
            hyp: tracks.iter().map(|t| TrackedPoint::new(t.id, t.x_m, t.y_m)).collect(),
        });
    }
    let min_frames = (cfg.min_track_share * rec.frames.len() as f64).ceil().max(1.0) as usize;
    let detections = per_track
        .values()
        .filter(|(n, _)| *n >= min_frames)
        .map(|&(n, sum)| sum * (1.0 / n as f64))
        .collect();
    let last_people = rec.frames.last().map(|f| f.truth.people.as_slice()).unwrap_or_default();
    Ok(RecordingResult {
        protocol: PetraRecording {
            name: rec.name.clone(),
            people: last_people.iter().map(|p| p.in_odom).collect(),
            detections,
        },
        ap,
        tracking: TrackingSequence { name: rec.name.clone(), frames },
        empty_frames,
        empty_detections,
    })
}
