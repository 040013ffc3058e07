//! The simulated pallet sets, with the robot's view (scan) and the truth (exact boxes and
//! poses) kept apart: detectors get [`PalletFrame::scan`] only.

use anyhow::Context;
use indicatif::ProgressBar;
use scanbench_detectors::pallet::{ImageConfig, PxBox};
use scanbench_sim::record::{Frame, Simulator};
use scanbench_sim::scenario::recipe::Overrides;
use scanbench_types::{HitKind, LaserScan, Point2, Pose2};

/// A pallet as the truth sees it in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthPallet {
    /// Pallet id.
    pub id: u32,
    /// Footprint centre and long-axis yaw, laser frame.
    pub pose_in_laser: Pose2,
    /// Box of its visible returns in the image (exact ranges of the beams that hit it,
    /// padded by [`TRUTH_PAD_PX`]); `None` when fewer than [`MIN_TRUTH_BEAMS`] beams hit it
    /// inside the window.
    pub bbox: Option<PxBox>,
    /// Beams that hit it.
    pub beams: usize,
}

/// Padding of truth boxes, pixels.
pub const TRUTH_PAD_PX: f64 = 2.0;
/// A pallet hit by fewer beams than this inside the window has no truth box.
pub const MIN_TRUTH_BEAMS: usize = 3;

/// One kept frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PalletFrame {
    /// Robot side: the noisy scan.
    pub scan: LaserScan,
    /// Truth side: every pallet.
    pub pallets: Vec<TruthPallet>,
}

impl PalletFrame {
    /// Truth boxes of the visible pallets.
    pub fn truth_boxes(&self) -> Vec<PxBox> {
        self.pallets.iter().filter_map(|p| p.bbox).collect()
    }
}

/// One recording's frames.
#[derive(Debug, Clone, PartialEq)]
pub struct PalletRecording {
    /// `<recipe>_<index>`.
    pub name: String,
    /// Frames in time order.
    pub frames: Vec<PalletFrame>,
}

/// The truth of a frame in the image geometry `img`.
pub fn frame_truth(frame: &Frame, img: &ImageConfig) -> Vec<TruthPallet> {
    let t = &frame.truth;
    let scan = &frame.robot.scan;
    t.pallets
        .iter()
        .map(|p| {
            let pts: Vec<Point2> = t
                .scan
                .beams
                .iter()
                .enumerate()
                .filter(|(_, b)| b.hit == HitKind::Pallet { pallet: p.id } && b.range_m.is_finite())
                .map(|(i, b)| {
                    let a = scan.beam_angle(i);
                    Point2::new(f64::from(b.range_m) * a.cos(), f64::from(b.range_m) * a.sin())
                })
                .filter(|&q| img.pixel_of(q).is_some())
                .collect();
            let bbox = (pts.len() >= MIN_TRUTH_BEAMS)
                .then(|| PxBox::around_cells(pts.iter().map(|&q| img.to_px(q)), TRUTH_PAD_PX))
                .flatten();
            let c = t.sensor_pose_in_world.inverse_transform_point(p.pose_in_world.translation());
            let yaw = p.pose_in_world.yaw_rad - t.sensor_pose_in_world.yaw_rad;
            TruthPallet {
                id: p.id,
                pose_in_laser: Pose2::new(c.x, c.y, yaw),
                bbox,
                beams: pts.len(),
            }
        })
        .collect()
}

/// Simulates `recipe` (`recordings` and `frames` override its sizes), keeping every `stride`th
/// frame, in parallel over recordings (the result does not depend on the thread count).
pub fn simulate(
    recipe: &str,
    seed: u64,
    recordings: Option<u32>,
    frames: Option<u32>,
    stride: u32,
    img: &ImageConfig,
    bar: &ProgressBar,
) -> anyhow::Result<Vec<PalletRecording>> {
    anyhow::ensure!(stride >= 1, "stride of `{recipe}` must be at least 1");
    let overrides = Overrides { recordings, frames_per_recording: frames };
    crate::experiment::for_each_recording(recipe, seed, overrides, bar, |scenario| {
        let mut sim =
            Simulator::new(scenario).with_context(|| format!("scenario `{}`", scenario.name))?;
        let mut frames = Vec::new();
        while let Some(frame) = sim.next_frame()? {
            bar.inc(1);
            if frame.index % stride == 0 {
                let pallets = frame_truth(&frame, img);
                frames.push(PalletFrame { scan: frame.robot.scan, pallets });
            }
        }
        Ok(PalletRecording { name: scenario.name.clone(), frames })
    })
}
