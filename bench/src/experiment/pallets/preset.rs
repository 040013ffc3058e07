//! Sizes of the pallet experiment.

use scanbench_detectors::pallet::{DetectorConfig, ImageConfig, ProposalConfig, TrackerConfig};
use serde::{Deserialize, Serialize};

/// A named size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// Minutes on 2 cores: 120 scans, narrow networks, the classifier on 64² canvases.
    Ci,
    /// The thesis' sizes: 565 scans, the Table 5.3 patch network, the classifier at 125².
    Standard,
}

impl Preset {
    /// Folder name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Ci => "ci",
            Preset::Standard => "standard",
        }
    }
}

/// How many recordings and frames of a recipe.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetSize {
    /// Recordings (default: the recipe's).
    pub recordings: Option<u32>,
    /// Frames per recording (default: the recipe's).
    pub frames: Option<u32>,
}

/// The patch network's widths (thesis Table 5.3: 40 filters, 64 hidden units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatchNet {
    /// Filters of both 3×3 convolutions.
    pub filters: usize,
    /// Units of the hidden fully connected layer.
    pub hidden: usize,
}

/// The classifier and its cross-validation (thesis Table 5.4: 250² canvas, conv 20×20×25,
/// max-pool 5 stride 2, SGD lr 0.03, batch 50, k = 5 and 10).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassifierSpec {
    /// Canvas side, pixels (the 250² image resampled to it).
    pub canvas: usize,
    /// Convolution kernel side.
    pub kernel: usize,
    /// Convolution filters.
    pub filters: usize,
    /// Max-pool window (stride 2).
    pub pool: usize,
    /// Epochs per fold.
    pub epochs: usize,
    /// Batch size.
    pub batch_size: usize,
    /// SGD learning rate (momentum 0.9).
    pub learning_rate: f64,
    /// The k of each cross-validation.
    pub folds: Vec<usize>,
    /// In the pipeline, the pallet probability the classifier needs to keep a detected box.
    pub threshold: f64,
}

/// Training schedule of the detector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Schedule {
    /// Epochs.
    pub detector_epochs: usize,
    /// Batch size.
    pub detector_batch: usize,
    /// SGD learning rate (momentum 0.9).
    pub detector_lr: f64,
    /// Background proposals (IoU < 0.1) sampled per image as extra negatives.
    pub background_per_scan: usize,
    /// Share of `pallet_scans` held out for the detector's AP (thesis: 0.3).
    pub test_fraction: f64,
}

/// Everything the experiment's size depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PresetConfig {
    /// Where these values came from.
    pub preset: Preset,
    /// Images, proposals, patch size, score threshold, NMS.
    pub detector: DetectorConfig,
    /// Patch network widths.
    pub patch_net: PatchNet,
    /// Classifier and k-fold.
    pub classifier: ClassifierSpec,
    /// Detector schedule.
    pub schedule: Schedule,
    /// Tracker parameters (the thesis').
    pub tracker: TrackerConfig,
    /// `pallet_scans`.
    pub scans: SetSize,
    /// `pallet_tracks`.
    pub tracks: SetSize,
}

impl PresetConfig {
    /// The preset's values.
    pub fn of(preset: Preset) -> Self {
        let detector = DetectorConfig {
            image: ImageConfig::thesis(),
            proposals: ProposalConfig::default(),
            patch: 32,
            score_threshold: 0.5,
            nms_overlap: 0.3,
        };
        let schedule = Schedule {
            detector_epochs: 6,
            detector_batch: 32,
            detector_lr: 0.01,
            background_per_scan: 4,
            test_fraction: 0.3,
        };
        let tracks = SetSize { recordings: None, frames: None };
        match preset {
            Preset::Ci => Self {
                preset,
                detector,
                patch_net: PatchNet { filters: 8, hidden: 16 },
                classifier: ClassifierSpec {
                    canvas: 64,
                    kernel: 5,
                    filters: 8,
                    pool: 5,
                    epochs: 4,
                    batch_size: 50,
                    learning_rate: 0.03,
                    folds: vec![5],
                    threshold: 0.5,
                },
                schedule,
                tracker: TrackerConfig::default(),
                scans: SetSize { recordings: Some(120), frames: Some(1) },
                tracks,
            },
            Preset::Standard => Self {
                preset,
                detector,
                patch_net: PatchNet { filters: 40, hidden: 64 },
                classifier: ClassifierSpec {
                    canvas: 125,
                    kernel: 10,
                    filters: 25,
                    pool: 5,
                    epochs: 5,
                    batch_size: 50,
                    learning_rate: 0.03,
                    folds: vec![5, 10],
                    threshold: 0.5,
                },
                schedule: Schedule { detector_epochs: 8, ..schedule },
                tracker: TrackerConfig::default(),
                scans: SetSize { recordings: None, frames: Some(1) },
                tracks,
            },
        }
    }

    /// Checks what the run would trip on later.
    pub fn validate(&self) -> anyhow::Result<()> {
        self.detector.image.validate().map_err(anyhow::Error::msg)?;
        let s = self.schedule;
        anyhow::ensure!(
            s.test_fraction > 0.0 && s.test_fraction < 1.0,
            "schedule.test_fraction must be in (0, 1), got {}",
            s.test_fraction
        );
        anyhow::ensure!(s.detector_epochs >= 1 && s.detector_batch >= 1, "detector schedule");
        anyhow::ensure!(self.detector.patch >= 8, "detector.patch must be at least 8");
        anyhow::ensure!(
            self.classifier.canvas > self.classifier.kernel + self.classifier.pool,
            "classifier canvas too small for its kernel and pool"
        );
        Ok(())
    }
}
