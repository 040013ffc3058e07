//! The tracking experiment: per `pallet_tracks` path, detector + tracker over its frames, and
//! against the truth the frame each pallet is confirmed, the false tracks, and the pose error.

use super::data::PalletRecording;
use crate::score::pallets::{PalletSymmetry, pose_error};
use scanbench_detectors::pallet::{
    PalletDetector, PalletPose, PalletTracker, TrackState, TrackerConfig, shown_track_poses,
    window_points,
};
use scanbench_types::LaserScan;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::time::Instant;

/// A track counts as following a pallet when its box overlaps the pallet's truth box by at
/// least this IoU (the face's box grows as the truck approaches, so 0.5 is too strict for a
/// 4-frame size average).
pub const FOLLOW_IOU: f64 = 0.3;

/// One pallet of one path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PalletRow {
    /// Path (recording).
    pub path: String,
    /// Pallets on the path.
    pub pallets_on_path: usize,
    /// Pallet id.
    pub pallet: u32,
    /// First frame (from 1) at which a shown track follows it; `None`: never confirmed.
    pub confirmed_frame: Option<usize>,
    /// Position error of the pose estimate at confirmation, cm.
    pub pos_err_confirm_cm: Option<f64>,
    /// Yaw error (modulo π) at confirmation, degrees.
    pub yaw_err_confirm_deg: Option<f64>,
    /// Position error at the last frame it is followed, cm.
    pub pos_err_end_cm: Option<f64>,
    /// Yaw error at the last frame it is followed, degrees.
    pub yaw_err_end_deg: Option<f64>,
    /// Frames in which a shown track follows it.
    pub frames_followed: usize,
    /// Frames in which its truth box exists.
    pub frames_visible: usize,
}

/// One path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathRow {
    /// Path (recording).
    pub path: String,
    /// Frames.
    pub frames: usize,
    /// Pallets.
    pub pallets: usize,
    /// Pallets confirmed.
    pub confirmed: usize,
    /// Tracks created.
    pub tracks_created: usize,
    /// Tracks that never followed a pallet.
    pub false_tracks: usize,
    /// False tracks the tracker deleted by the end.
    pub false_tracks_deleted: usize,
    /// False tracks ever shown.
    pub false_tracks_shown: usize,
}

/// One frame of one track, for the plots.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackPoint {
    /// Path.
    pub path: String,
    /// Frame from 1.
    pub frame: usize,
    /// Track id (0 for a truth pallet row).
    pub track: u64,
    /// Truth pallet id followed (0: none; for a truth row, the pallet).
    pub pallet: u32,
    /// Box centre, lateral position in the laser frame, metres (left positive).
    pub y_m: f64,
    /// Box centre, forward distance, metres.
    pub x_m: f64,
    /// Shown.
    pub shown: bool,
}

/// Everything the tracking experiment measured.
#[derive(Debug, Clone, Default)]
pub struct TrackingOutcome {
    /// Per pallet.
    pub pallets: Vec<PalletRow>,
    /// Per path.
    pub paths: Vec<PathRow>,
    /// Tracks (and truth) per frame.
    pub points: Vec<TrackPoint>,
    /// Seconds to process each path (detector + tracker + pose), wall time: not deterministic,
    /// kept out of the byte-identical outputs.
    pub seconds_per_path: Vec<(String, f64)>,
}

/// Position (cm) and yaw (degrees) error of the pose fitted for `track`, if any.
fn errors(
    track: &TrackState,
    poses: &[(u64, PalletPose)],
    truth: scanbench_types::Pose2,
) -> (Option<f64>, Option<f64>) {
    match poses.iter().find(|(id, _)| *id == track.id) {
        Some((_, p)) => {
            let e = pose_error(&p.pose, &truth, PalletSymmetry::HalfTurn);
            (Some(100.0 * e.position_m), Some(e.yaw_deg()))
        }
        None => (None, None),
    }
}

/// Runs the detector and a fresh tracker over every path.
pub fn run_tracking(
    det: &PalletDetector,
    paths: &[PalletRecording],
    cfg: TrackerConfig,
) -> TrackingOutcome {
    let mut out = TrackingOutcome::default();
    for rec in paths {
        let started = Instant::now();
        let mut tracker = PalletTracker::new(cfg);
        let mut created = BTreeSet::new();
        let mut deleted = BTreeSet::new();
        let mut ever_followed: BTreeSet<u64> = BTreeSet::new();
        let mut ever_shown: BTreeSet<u64> = BTreeSet::new();
        let ids: Vec<u32> = rec
            .frames
            .first()
            .map(|f| f.pallets.iter().map(|p| p.id).collect())
            .unwrap_or_default();
        let mut rows: BTreeMap<u32, PalletRow> = ids
            .iter()
            .map(|&id| {
                (
                    id,
                    PalletRow {
                        path: rec.name.clone(),
                        pallets_on_path: ids.len(),
                        pallet: id,
                        confirmed_frame: None,
                        pos_err_confirm_cm: None,
                        yaw_err_confirm_deg: None,
                        pos_err_end_cm: None,
                        yaw_err_end_deg: None,
                        frames_followed: 0,
                        frames_visible: 0,
                    },
                )
            })
            .collect();
        // Robot side: the scans only. The path is recorded, so its frames are detected ahead,
        // shared out among the cores, and tracked in order.
        let scans: Vec<&LaserScan> = rec.frames.iter().map(|f| &f.scan).collect();
        let per_frame = det.detect_frames(&scans);
        for ((fi, frame), detections) in rec.frames.iter().enumerate().zip(per_frame) {
            let mut followed_now: BTreeSet<u32> = BTreeSet::new();
            let ev = tracker.step(&detections);
            created.extend(ev.created);
            deleted.extend(ev.deleted);
            let tracks = tracker.tracks();
            let points = window_points(&frame.scan, &det.config.image);
            // Truth side, after detection, tracking and the poses (which see only the scan
            // and the tracks).
            let poses = shown_track_poses(&tracks, &points, &det.config.image);
            for t in &tracks {
                if t.shown {
                    ever_shown.insert(t.id);
                }
                let followed = frame
                    .pallets
                    .iter()
                    .filter_map(|p| p.bbox.map(|b| (p, b.iou(&t.bbox))))
                    .filter(|(_, iou)| *iou >= FOLLOW_IOU)
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(p, _)| p);
                if let Some(p) = followed {
                    ever_followed.insert(t.id);
                    if t.shown
                        && let Some(row) = rows.get_mut(&p.id)
                    {
                        followed_now.insert(p.id);
                        let (pos, yaw) = errors(t, &poses, p.pose_in_laser);
                        if row.confirmed_frame.is_none() {
                            row.confirmed_frame = Some(fi + 1);
                            (row.pos_err_confirm_cm, row.yaw_err_confirm_deg) = (pos, yaw);
                        }
                        (row.pos_err_end_cm, row.yaw_err_end_deg) = (pos, yaw);
                    }
                }
                let (cx, cy) = t.bbox.center();
                let c = det.config.image.to_laser(cx, cy);
                out.points.push(TrackPoint {
                    path: rec.name.clone(),
                    frame: fi + 1,
                    track: t.id,
                    pallet: followed.map_or(0, |p| p.id),
                    y_m: c.y,
                    x_m: c.x,
                    shown: t.shown,
                });
            }
            for id in &followed_now {
                if let Some(row) = rows.get_mut(id) {
                    row.frames_followed += 1;
                }
            }
            for p in &frame.pallets {
                if let Some(b) = p.bbox {
                    if let Some(row) = rows.get_mut(&p.id) {
                        row.frames_visible += 1;
                    }
                    let (cx, cy) = b.center();
                    let c = det.config.image.to_laser(cx, cy);
                    out.points.push(TrackPoint {
                        path: rec.name.clone(),
                        frame: fi + 1,
                        track: 0,
                        pallet: p.id,
                        y_m: c.y,
                        x_m: c.x,
                        shown: true,
                    });
                }
            }
        }
        out.seconds_per_path.push((rec.name.clone(), started.elapsed().as_secs_f64()));
        let false_tracks: Vec<u64> = created.difference(&ever_followed).copied().collect();
        out.paths.push(PathRow {
            path: rec.name.clone(),
            frames: rec.frames.len(),
            pallets: ids.len(),
            confirmed: rows.values().filter(|r| r.confirmed_frame.is_some()).count(),
            tracks_created: created.len(),
            false_tracks: false_tracks.len(),
            false_tracks_deleted: false_tracks.iter().filter(|t| deleted.contains(t)).count(),
            false_tracks_shown: false_tracks.iter().filter(|t| ever_shown.contains(t)).count(),
        });
        out.pallets.extend(rows.into_values());
    }
    out
}
