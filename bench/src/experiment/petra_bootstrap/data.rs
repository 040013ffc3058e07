//! Simulated sets of the experiment, held in memory, with the robot's view and the truth kept
//! apart: detectors are handed [`RobotView`] only; labellers and scoring read [`FrameTruth`]
//! and the RTLS readings.

use super::preset::SetSize;
use anyhow::Context;
use indicatif::ProgressBar;
use scanbench_sim::agents::{Rtls, RtlsConfig, RtlsTag};
use scanbench_sim::record::Simulator;
use scanbench_sim::scenario::derive_seed;
use scanbench_sim::scenario::recipe::Overrides;
use scanbench_types::{LaserScan, Point2, Pose2, ScanTruth};
use std::collections::BTreeMap;

/// What the robot perceives at one frame: all a detector may use.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotView {
    /// The noisy scan.
    pub scan: LaserScan,
    /// The laser's pose in the odom frame (odometry composed with the known mount).
    pub laser_in_odom: Pose2,
}

/// A ground-truth person at one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthPerson {
    /// Scenario person id.
    pub id: u32,
    /// Body centre in the laser frame.
    pub in_laser: Point2,
    /// Body centre in the odom frame (where the tracker works).
    pub in_odom: Point2,
    /// Beams of this scan that hit one of the person's legs.
    pub leg_beams: usize,
}

/// The simulator's exact truth at one frame (labellers and scoring only).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTruth {
    /// Every person.
    pub people: Vec<TruthPerson>,
    /// Exact per-beam ranges and hits of the scan.
    pub scan: ScanTruth,
}

/// One kept frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameData {
    /// Robot side.
    pub robot: RobotView,
    /// Truth side.
    pub truth: FrameTruth,
    /// The latest KIO RTLS estimate of each tag, projected into the laser frame with the
    /// robot's localisation (PeTra's labelling step; an external sensor, not the truth).
    pub tags_in_laser: Vec<Point2>,
    /// For the ablation: a second RTLS that tags *every* person (mean error 0.30 m), as the
    /// person's true centre and the RTLS error, both in the laser frame, in person order. A
    /// reading with `k` times the error is `truth + k · error`, exactly the model's reading
    /// at `k · 0.30` m mean error (the error scales linearly with its calibrated scale).
    pub rtls_all: Vec<TagSample>,
}

/// One person's RTLS sample for the ablation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagSample {
    /// Person id.
    pub person: u32,
    /// True centre, laser frame.
    pub truth_in_laser: Point2,
    /// RTLS error (reading − truth) rotated into the laser frame.
    pub error_in_laser: Point2,
}

impl FrameData {
    /// Tag positions for an RTLS with `error_scale` × the 0.30 m mean error carrying at most
    /// `max_tags` tags (the first people by id).
    pub fn scaled_tags(&self, error_scale: f64, max_tags: usize) -> Vec<Point2> {
        self.rtls_all
            .iter()
            .take(max_tags)
            .map(|t| t.truth_in_laser + t.error_in_laser * error_scale)
            .collect()
    }
}

/// One recording's kept frames.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingData {
    /// Recording name (`<recipe>_<index>`).
    pub name: String,
    /// Frames in time order.
    pub frames: Vec<FrameData>,
}

impl RecordingData {
    /// Frames kept in all recordings.
    pub fn total_frames(recordings: &[RecordingData]) -> usize {
        recordings.iter().map(|r| r.frames.len()).sum()
    }
}

/// Simulates the recordings of `recipe` for `seed` at `size`, in parallel over recordings
/// (the result does not depend on the thread count: each recording has its own seed).
pub fn simulate(
    recipe: &str,
    seed: u64,
    size: SetSize,
    bar: &ProgressBar,
) -> anyhow::Result<Vec<RecordingData>> {
    anyhow::ensure!(size.stride >= 1, "stride of set `{recipe}` must be at least 1");
    let overrides =
        Overrides { recordings: size.recordings, frames_per_recording: size.frames_per_recording };
    crate::experiment::for_each_recording(recipe, seed, overrides, bar, |scenario| {
        simulate_one(scenario, size.stride, bar)
    })
}

/// An RTLS with one tag per person of the scenario (for the tag-count and error ablation).
fn everyone_rtls(sim: &Simulator, seed: u64) -> anyhow::Result<Rtls> {
    let r = sim.resolved();
    let tags: Vec<RtlsTag> = r
        .people
        .iter()
        .enumerate()
        .map(|(k, p)| RtlsTag { tag_id: k as u32 + 1, person: p.id })
        .collect();
    let config = RtlsConfig { max_tags: tags.len().max(1), ..RtlsConfig::default() };
    let b = r.scene.bounds;
    Ok(Rtls::new(config, tags, b.min, b.max, derive_seed(seed, 0xAB1A))?)
}

fn simulate_one(
    scenario: &scanbench_sim::scenario::Scenario,
    stride: u32,
    bar: &ProgressBar,
) -> anyhow::Result<RecordingData> {
    let mut sim =
        Simulator::new(scenario).with_context(|| format!("scenario `{}`", scenario.name))?;
    let sensor_in_base = sim.resolved().sensor_in_base;
    let mut latest_tag: BTreeMap<u32, Point2> = BTreeMap::new();
    let mut all_rtls = everyone_rtls(&sim, scenario.seed)?;
    let mut latest_all: BTreeMap<u32, Point2> = BTreeMap::new();
    let mut frames = Vec::new();
    while let Some(frame) = sim.next_frame()? {
        bar.inc(1);
        for reading in &frame.rtls {
            latest_tag.insert(reading.tag_id, reading.position);
        }
        for reading in all_rtls.poll(frame.stamp_s, &frame.truth.people)? {
            latest_all.insert(reading.person, reading.position);
        }
        if frame.index % stride != 0 {
            continue;
        }
        let truth = &frame.truth;
        let laser_in_odom = frame.robot.odometry.pose.compose(&sensor_in_base);
        let odom_from_world = |p: Point2| {
            let in_base = truth.robot_pose_in_world.inverse_transform_point(p);
            frame.robot.odometry.pose.transform_point(in_base)
        };
        let people = truth
            .people
            .iter()
            .map(|p| TruthPerson {
                id: p.id,
                in_laser: truth.sensor_pose_in_world.inverse_transform_point(p.center),
                in_odom: odom_from_world(p.center),
                leg_beams: truth.scan.beams_on_person(p.id).count(),
            })
            .collect();
        let tags_in_laser = latest_tag
            .values()
            .map(|&p| truth.sensor_pose_in_world.inverse_transform_point(p))
            .collect();
        let to_laser = truth.sensor_pose_in_world;
        let rtls_all = truth
            .people
            .iter()
            .filter_map(|p| {
                let reading = *latest_all.get(&p.id)?;
                Some(TagSample {
                    person: p.id,
                    truth_in_laser: to_laser.inverse_transform_point(p.center),
                    error_in_laser: (reading - p.center).rotated(-to_laser.yaw_rad),
                })
            })
            .collect();
        frames.push(FrameData {
            robot: RobotView { scan: frame.robot.scan, laser_in_odom },
            truth: FrameTruth { people, scan: truth.scan.clone() },
            tags_in_laser,
            rtls_all,
        });
    }
    Ok(RecordingData { name: scenario.name.clone(), frames })
}
