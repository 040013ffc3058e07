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
use scanbench_types::{LaserScan, Odometry, Point2, Pose2, Track};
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

    /// The people of one scan in the frame `laser_in_odom` maps the laser into (identity: the
    /// laser frame): `(people, unpaired legs)`.
    fn detect(
        &mut self,
        scan: &LaserScan,
        laser_in_odom: Pose2,
    ) -> anyhow::Result<(Vec<scanbench_types::Detection>, Vec<scanbench_types::Detection>)> {
        let view = RobotView { scan: scan.clone(), laser_in_odom };
        let det = match self {
            AnyDetector::Baseline(d) => PeopleDetector::detect(d, &view)?,
            AnyDetector::Cnn(d) => d.detect(&view)?,
        };
        let frame = det.frame.transformed(&laser_in_odom);
        Ok((frame.person_detections(), frame.unpaired_leg_detections()))
    }
}

/// Where the laser was in `odom` at `stamp_s`: the odometry message nearest in time (ties: the
/// earlier) composed with the laser's mounting on `base_link`; `None` without odometry.
pub fn laser_in_odom_at(
    odometry: &[Odometry],
    stamp_s: f64,
    laser_in_base: Pose2,
) -> Option<Pose2> {
    let i = odometry.partition_point(|o| o.stamp_s < stamp_s);
    let best = [i.checked_sub(1), (i < odometry.len()).then_some(i)].into_iter().flatten().min_by(
        |&a, &b| {
            let d = |k: usize| (odometry[k].stamp_s - stamp_s).abs();
            d(a).total_cmp(&d(b))
        },
    )?;
    Some(odometry[best].pose.compose(&laser_in_base))
}

/// Runs `detector` and a fresh PeTra tracker over `scans`. With `odometry` (sorted by stamp)
/// the tracker runs in `odom`, so tracks of a driving robot stay put in the world; without, in
/// the laser frame. Detections and tracks come out in the laser frame of their scan either way
/// (tracks also in `odom`, [`DetectedFrame::tracks_odom`]). A header stamp that goes backwards
/// (real bags are in receive order) is held at the previous one for the tracker.
pub fn run_detection(
    detector: &mut AnyDetector,
    scans: &[LaserScan],
    log_ns: &[u64],
    odometry: &[Odometry],
    laser_in_base: Pose2,
) -> anyhow::Result<Vec<DetectedFrame>> {
    anyhow::ensure!(
        odometry.windows(2).all(|w| w[0].stamp_s <= w[1].stamp_s),
        "odometry stamps are not in order"
    );
    let mut tracker = Tracker::new(TrackerConfig::default())?;
    let mut out = Vec::with_capacity(scans.len());
    let mut last_s = f64::NEG_INFINITY;
    for (k, scan) in scans.iter().enumerate() {
        let pose = laser_in_odom_at(odometry, scan.stamp_s, laser_in_base).unwrap_or_default();
        let (people, legs) = detector.detect(scan, pose).with_context(|| format!("scan {k}"))?;
        last_s = scan.stamp_s.max(last_s);
        let tracks_odom = tracker
            .update(last_s, &people, &legs)
            .with_context(|| format!("tracking scan {k} (stamp {} s)", scan.stamp_s))?;
        let to_laser = |x: f64, y: f64| pose.inverse_transform_point(Point2::new(x, y));
        let detections = people
            .iter()
            .map(|d| {
                let p = to_laser(d.x_m, d.y_m);
                scanbench_types::Detection { x_m: p.x, y_m: p.y, ..*d }
            })
            .collect();
        let tracks = tracks_odom
            .iter()
            .map(|t| {
                let p = to_laser(t.x_m, t.y_m);
                let v = Point2::new(t.vx_mps, t.vy_mps).rotated(-pose.yaw_rad);
                Track { x_m: p.x, y_m: p.y, vx_mps: v.x, vy_mps: v.y, ..*t }
            })
            .collect();
        out.push(DetectedFrame {
            scan: scan.clone(),
            log_ns: log_ns.get(k).copied().unwrap_or(0),
            detections,
            tracks,
            tracks_odom,
        });
    }
    Ok(out)
}

/// Writes `dir/detections.csv` (`frame,time_s,id,x_m,y_m,score`, `id` the index in the frame)
/// and `dir/tracks.csv` (`frame,time_s,id,x_m,y_m,vx_mps,vy_mps` in the laser frame, then
/// `x_odom_m,y_odom_m` where the tracker ran), each atomically.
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
        writeln!(w, "frame,time_s,id,x_m,y_m,vx_mps,vy_mps,x_odom_m,y_odom_m")?;
        for (k, f) in frames.iter().enumerate() {
            for (t, o) in f.tracks.iter().zip(&f.tracks_odom) {
                writeln!(
                    w,
                    "{k},{},{},{},{},{},{},{},{}",
                    f.scan.stamp_s, t.id, t.x_m, t.y_m, t.vx_mps, t.vy_mps, o.x_m, o.y_m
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
