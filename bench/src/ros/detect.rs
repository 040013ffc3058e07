//! Running a people detector and PeTra's tracker over imported scans, in the laser frame, and
//! writing `detections.csv` and `tracks.csv`.

use super::mcap::DetectedFrame;
use super::write_atomically;
use crate::experiment::petra_bootstrap::{CnnDetector, PeopleDetector, RobotView};
use anyhow::Context as _;
use scanbench_detectors::nn::{UNet, UNetConfig};
use scanbench_detectors::petra::{
    BaselineConfig, GeometricLegDetector, PetraConfig, PetraDetector, Tracker, TrackerConfig,
};
use scanbench_types::{LaserScan, Pose2};
use std::io::Write as _;
use std::path::Path;

/// Which detector runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DetectorChoice {
    /// The geometric leg detector (segments, circle fit, leg pairing).
    Baseline,
    /// PeTra with the published bootstrapping model (`petra_bootstrapping.safetensors`).
    PublishedPetra,
}

/// The file of the published model [`DetectorChoice::PublishedPetra`] loads.
pub const PUBLISHED_MODEL: &str = "petra_bootstrapping.safetensors";

/// A boxed detector: scan in, people (laser frame) out.
pub enum AnyDetector {
    /// The baseline.
    Baseline(GeometricLegDetector),
    /// PeTra with a U-Net.
    Cnn(Box<CnnDetector>),
}

impl AnyDetector {
    /// Builds `choice`; the published model is read from `models/`[`PUBLISHED_MODEL`].
    pub fn new(choice: DetectorChoice, models: &Path) -> anyhow::Result<Self> {
        Ok(match choice {
            DetectorChoice::Baseline => {
                AnyDetector::Baseline(GeometricLegDetector::new(BaselineConfig::default())?)
            }
            DetectorChoice::PublishedPetra => {
                let path = models.join(PUBLISHED_MODEL);
                anyhow::ensure!(
                    path.is_file(),
                    "published PeTra model {} not found (give --petra-models DIR)",
                    path.display()
                );
                let net = UNet::load_keras(&path, UNetConfig::petra())
                    .with_context(|| format!("loading {}", path.display()))?;
                AnyDetector::Cnn(Box::new(CnnDetector::new(PetraDetector::new(
                    PetraConfig::original(),
                    net,
                )?)))
            }
        })
    }

    /// The people of one scan, laser frame: `(people, unpaired legs)`.
    fn detect(
        &mut self,
        scan: &LaserScan,
    ) -> anyhow::Result<(Vec<scanbench_types::Detection>, Vec<scanbench_types::Detection>)> {
        let view = RobotView { scan: scan.clone(), laser_in_odom: Pose2::default() };
        let det = match self {
            AnyDetector::Baseline(d) => PeopleDetector::detect(d, &view)?,
            AnyDetector::Cnn(d) => d.detect(&view)?,
        };
        Ok((det.frame.person_detections(), det.frame.unpaired_leg_detections()))
    }
}

/// Runs `detector` and a fresh PeTra tracker (laser frame) over `scans`. A header stamp that
/// goes backwards (real bags are in receive order) is held at the previous one for the tracker.
pub fn run_detection(
    detector: &mut AnyDetector,
    scans: &[LaserScan],
    log_ns: &[u64],
) -> anyhow::Result<Vec<DetectedFrame>> {
    let mut tracker = Tracker::new(TrackerConfig::default())?;
    let mut out = Vec::with_capacity(scans.len());
    let mut last_s = f64::NEG_INFINITY;
    for (k, scan) in scans.iter().enumerate() {
        let (people, legs) = detector.detect(scan).with_context(|| format!("scan {k}"))?;
        last_s = scan.stamp_s.max(last_s);
        let tracks = tracker
            .update(last_s, &people, &legs)
            .with_context(|| format!("tracking scan {k} (stamp {} s)", scan.stamp_s))?;
        out.push(DetectedFrame {
            scan: scan.clone(),
            log_ns: log_ns.get(k).copied().unwrap_or(0),
            detections: people,
            tracks,
        });
    }
    Ok(out)
}

/// Writes `dir/detections.csv` (`frame,time_s,id,x_m,y_m,score`, `id` the index in the frame)
/// and `dir/tracks.csv` (`frame,time_s,id,x_m,y_m,vx_mps,vy_mps`), laser frame, each
/// atomically.
pub fn write_csv(frames: &[DetectedFrame], dir: &Path) -> anyhow::Result<()> {
    write_atomically(&dir.join("detections.csv"), |w| {
        writeln!(w, "frame,time_s,id,x_m,y_m,score")?;
        for (k, f) in frames.iter().enumerate() {
            for (i, d) in f.detections.iter().enumerate() {
                writeln!(w, "{k},{},{i},{},{},{}", f.scan.stamp_s, d.x_m, d.y_m, d.score)?;
            }
        }
        Ok(())
    })?;
    write_atomically(&dir.join("tracks.csv"), |w| {
        writeln!(w, "frame,time_s,id,x_m,y_m,vx_mps,vy_mps")?;
        for (k, f) in frames.iter().enumerate() {
            for t in &f.tracks {
                writeln!(
                    w,
                    "{k},{},{},{},{},{},{}",
                    f.scan.stamp_s, t.id, t.x_m, t.y_m, t.vx_mps, t.vy_mps
                )?;
            }
        }
        Ok(())
    })
}

/// Reads `detections.csv` as written by [`write_csv`]: per frame index, the `(x, y)` in the
/// laser frame.
pub fn read_detections_csv(path: &Path) -> anyhow::Result<Vec<(usize, f64, f64)>> {
    read_rows(path, |f| {
        Some((f.first()?.parse().ok()?, f.get(3)?.parse().ok()?, f.get(4)?.parse().ok()?))
    })
}

/// Reads `tracks.csv` as written by [`write_csv`]: `(frame, track id, x, y)`, laser frame.
pub fn read_tracks_csv(path: &Path) -> anyhow::Result<Vec<(usize, u64, f64, f64)>> {
    read_rows(path, |f| {
        Some((
            f.first()?.parse().ok()?,
            f.get(2)?.parse().ok()?,
            f.get(3)?.parse().ok()?,
            f.get(4)?.parse().ok()?,
        ))
    })
}

/// The rows after the header of a comma-separated file, each parsed by `parse`; a row it
/// rejects is an error naming the file and line.
fn read_rows<T>(path: &Path, parse: impl Fn(&[&str]) -> Option<T>) -> anyhow::Result<Vec<T>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        out.push(
            parse(&fields)
                .with_context(|| format!("{}:{}: bad row `{line}`", path.display(), i + 1))?,
        );
    }
    Ok(out)
}
