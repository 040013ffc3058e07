//! Sizes of the bootstrapping experiment: `ci` (minutes, small U-Net), `standard` (the PeTra
//! U-Net, under an hour), `paper` (the paper's dataset sizes and 30 epochs).

use scanbench_detectors::nn::{DiceReduction, Loss, UNetConfig};
use scanbench_detectors::petra::OccupancyConfig;
use serde::{Deserialize, Serialize};

/// Named size preset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// A few minutes on 2 cores: 128² maps at 4 cm, a 3-level U-Net with 4-8-16 channels,
    /// small sets.
    Ci,
    /// Under an hour on 2 cores: the paper's 256² map at 2 cm and the PeTra U-Net.
    Standard,
    /// The paper's sizes: 57,827 and 16,408 pairs, 30 epochs.
    Paper,
}

impl Preset {
    /// Its name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Ci => "ci",
            Preset::Standard => "standard",
            Preset::Paper => "paper",
        }
    }
}

/// Size of one simulated set: the first `recordings` of the recipe's expansion, each
/// `frames_per_recording` long, of which every `stride`-th frame is kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetSize {
    /// Recordings (`None`: the recipe's).
    pub recordings: Option<u32>,
    /// Simulated frames per recording (`None`: the recipe's).
    pub frames_per_recording: Option<u32>,
    /// Keep every `stride`-th frame (consecutive 10 Hz scans are nearly identical).
    pub stride: u32,
}

/// Training schedule of each CNN.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Schedule {
    /// Epochs.
    pub epochs: usize,
    /// Images per step.
    pub batch_size: usize,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Held-out share for validation and threshold calibration (paper: 0.2).
    pub val_fraction: f64,
    /// Training loss (PeTra: negative Dice with smoothing 1).
    #[serde(default)]
    pub loss: Loss,
}

/// Everything the experiment's size depends on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PresetConfig {
    /// The preset these values came from.
    pub preset: Preset,
    /// Map geometry of the CNNs trained here.
    pub occupancy: OccupancyConfig,
    /// U-Net of the CNNs trained here.
    pub unet: UNetConfig,
    /// `petra_v1` (KIO-labelled training set).
    pub petra_v1: SetSize,
    /// `petra_v2` (bootstrapping set).
    pub petra_v2: SetSize,
    /// `corridor_eval` (the test set).
    pub corridor_eval: SetSize,
    /// Training schedule.
    pub schedule: Schedule,
    /// Evaluate the published PeTra models too (256² forward per scan; skipped when
    /// `../shared/petra_models` is absent).
    pub published_models: bool,
}

impl PresetConfig {
    /// The values of a preset.
    pub fn of(preset: Preset) -> Self {
        let corridor = SetSize { recordings: None, frames_per_recording: Some(30), stride: 1 };
        match preset {
            Preset::Ci => Self {
                preset,
                // 4 cm pixels: at 8 cm the two legs of a standing person (gap 0-15 cm) merge
                // into one blob too often for PeTra's leg pairing.
                occupancy: OccupancyConfig {
                    size_px: 128,
                    resolution_m: 0.04,
                    ..OccupancyConfig::petra()
                },
                unet: UNetConfig {
                    input_size_px: 128,
                    in_channels: 1,
                    base_channels: 4,
                    depth: 3,
                    pool: 4,
                },
                petra_v1: SetSize {
                    recordings: Some(24),
                    frames_per_recording: Some(100),
                    stride: 4,
                },
                petra_v2: SetSize {
                    recordings: Some(18),
                    frames_per_recording: Some(100),
                    stride: 4,
                },
                corridor_eval: SetSize { frames_per_recording: Some(20), ..corridor },
                schedule: Schedule {
                    epochs: 8,
                    batch_size: 16,
                    learning_rate: 1e-3,
                    val_fraction: 0.2,
                    loss: Loss::petra(),
                },
                published_models: true,
            },
            Preset::Standard => Self {
                preset,
                occupancy: OccupancyConfig::petra(),
                unet: UNetConfig::petra(),
                // All 81 / 42 recordings of the paper's sets, 12 s each, every 6th scan kept
                // (1,620 and 840 scans): 30-35 minutes a seed on a loaded 2-core machine.
                petra_v1: SetSize {
                    recordings: Some(81),
                    frames_per_recording: Some(120),
                    stride: 6,
                },
                petra_v2: SetSize {
                    recordings: Some(42),
                    frames_per_recording: Some(120),
                    stride: 6,
                },
                corridor_eval: corridor,
                schedule: Schedule {
                    epochs: 5,
                    batch_size: 16,
                    learning_rate: 1e-3,
                    val_fraction: 0.2,
                    loss: Loss::DiceBce {
                        smooth: 1.0,
                        reduction: DiceReduction::Batch,
                        bce_weight: 1.0,
                    },
                },
                published_models: true,
            },
            Preset::Paper => Self {
                preset,
                occupancy: OccupancyConfig::petra(),
                unet: UNetConfig::petra(),
                petra_v1: SetSize { recordings: None, frames_per_recording: None, stride: 1 },
                petra_v2: SetSize { recordings: None, frames_per_recording: None, stride: 1 },
                corridor_eval: corridor,
                schedule: Schedule {
                    epochs: 30,
                    batch_size: 128,
                    learning_rate: 5e-4,
                    val_fraction: 0.2,
                    loss: Loss::petra(),
                },
                published_models: true,
            },
        }
    }
}
