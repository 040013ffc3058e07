//! What a training run is told ([`TrainConfig`]) and what it reports per epoch
//! ([`EpochMetrics`]).

use serde::{Deserialize, Serialize};

use super::loss::Loss;
use super::optim::OptimizerConfig;
use super::train_error::{Result, TrainError};

/// Stop when the monitored loss (validation loss, or training loss without a validation set)
/// has not improved by more than `min_delta` for `patience` epochs in a row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EarlyStop {
    /// Epochs without improvement tolerated.
    pub patience: usize,
    /// The smallest decrease that counts as an improvement.
    pub min_delta: f64,
}

/// A training run's settings. Everything but `epochs` and `early_stop` must be unchanged to
/// resume from a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Epochs to run in all (a resumed run continues up to this count).
    pub epochs: usize,
    /// Images per optimiser step.
    pub batch_size: usize,
    /// Share of the dataset held out for validation, in `[0, 1)`.
    pub val_fraction: f64,
    /// Master seed: split and per-epoch shuffles derive from it.
    pub seed: u64,
    /// The loss.
    pub loss: Loss,
    /// The optimiser.
    pub optimizer: OptimizerConfig,
    /// Skip the last, smaller batch of an epoch instead of training on it.
    pub drop_last: bool,
    /// Optional early stopping.
    pub early_stop: Option<EarlyStop>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self::petra()
    }
}

impl TrainConfig {
    /// PeTra's recipe: negative Dice (smoothing 1), Adam lr 5e-4, batch 128, 30 epochs; 10 % of
    /// the data held out for validation (our choice).
    pub fn petra() -> Self {
        Self {
            epochs: 30,
            batch_size: 128,
            val_fraction: 0.1,
            seed: 0,
            loss: Loss::petra(),
            optimizer: OptimizerConfig::petra(),
            drop_last: false,
            early_stop: None,
        }
    }

    /// Rejects settings no run can use.
    pub fn validate(&self) -> Result<()> {
        if self.batch_size == 0 {
            let reason = "must be at least 1".into();
            return Err(TrainError::InvalidConfig { field: "batch_size", reason });
        }
        if !(0.0..1.0).contains(&self.val_fraction) {
            let reason = format!("must be in [0, 1), got {}", self.val_fraction);
            return Err(TrainError::InvalidConfig { field: "val_fraction", reason });
        }
        if let Some(stop) = self.early_stop
            && !(stop.min_delta.is_finite() && stop.min_delta >= 0.0)
        {
            let reason = format!("must be finite and >= 0, got {}", stop.min_delta);
            return Err(TrainError::InvalidConfig { field: "early_stop.min_delta", reason });
        }
        self.optimizer.validate()
    }

    /// Checks that a run checkpointed with `stored` can continue under `self`.
    pub fn check_resume(&self, stored: &Self) -> Result<()> {
        fn same<T: PartialEq + std::fmt::Debug>(field: &'static str, a: &T, b: &T) -> Result<()> {
            if a == b {
                Ok(())
            } else {
                let (checkpoint, config) = (format!("{a:?}"), format!("{b:?}"));
                Err(TrainError::ResumeMismatch { field, checkpoint, config })
            }
        }
        same("batch_size", &stored.batch_size, &self.batch_size)?;
        same("val_fraction", &stored.val_fraction, &self.val_fraction)?;
        same("seed", &stored.seed, &self.seed)?;
        same("loss", &stored.loss, &self.loss)?;
        same("optimizer", &stored.optimizer, &self.optimizer)?;
        same("drop_last", &stored.drop_last, &self.drop_last)
    }
}

/// What one epoch did. Losses are image-weighted means of the batch losses; accuracy and Dice
/// are recomputed from pixel counts summed over the epoch ([`super::PixelCounts`]); training
/// metrics are measured on the fly, while the weights change.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpochMetrics {
    /// 1 for the first epoch.
    pub epoch: usize,
    /// Optimiser steps taken in this epoch.
    pub steps: u64,
    /// Training images seen.
    pub train_images: usize,
    /// Mean training loss.
    #[serde(with = "exact_f64")]
    pub train_loss: f64,
    /// Training pixel accuracy at probability 0.5.
    #[serde(with = "exact_opt_f64")]
    pub train_accuracy: Option<f64>,
    /// Training hard Dice at probability 0.5.
    #[serde(with = "exact_opt_f64")]
    pub train_dice: Option<f64>,
    /// Validation images (0 without a validation set).
    pub val_images: usize,
    /// Mean validation loss.
    #[serde(with = "exact_opt_f64")]
    pub val_loss: Option<f64>,
    /// Validation pixel accuracy at probability 0.5.
    #[serde(with = "exact_opt_f64")]
    pub val_accuracy: Option<f64>,
    /// Validation hard Dice at probability 0.5.
    #[serde(with = "exact_opt_f64")]
    pub val_dice: Option<f64>,
    /// Wall time of the epoch (training and validation), seconds.
    pub duration_s: f64,
    /// Training throughput, images per second.
    pub train_images_per_s: f64,
    /// Early stopping ended the run after this epoch.
    pub stopped_early: bool,
}

impl EpochMetrics {
    /// The same metrics without the wall-clock fields (for comparing runs).
    pub fn without_timing(&self) -> Self {
        Self { duration_s: 0.0, train_images_per_s: 0.0, ..self.clone() }
    }
}

/// Early-stopping bookkeeping carried across epochs (and checkpoints).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EarlyStopState {
    /// Best monitored loss so far.
    #[serde(with = "exact_opt_f64")]
    pub best: Option<f64>,
    /// Epochs since it last improved.
    pub bad_epochs: usize,
    /// The run has stopped.
    pub stopped: bool,
}

impl EarlyStopState {
    /// Records an epoch's monitored loss; returns whether to stop now.
    pub fn update(&mut self, rule: Option<EarlyStop>, loss: f64) -> bool {
        let Some(rule) = rule else { return false };
        match self.best {
            Some(best) if loss >= best - rule.min_delta => self.bad_epochs += 1,
            _ => {
                self.best = Some(loss);
                self.bad_epochs = 0;
            }
        }
        self.stopped = self.bad_epochs >= rule.patience;
        self.stopped
    }
}

/// `f64` stored as a decimal string (Rust's shortest round-trip form), so a checkpoint's
/// metrics read back bit for bit (JSON number parsing may be off by one ulp).
mod exact_f64 {
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&format!("{v:?}"))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        String::deserialize(d)?.parse().map_err(D::Error::custom)
    }
}

/// [`exact_f64`] for an optional value (`null` for `None`).
mod exact_opt_f64 {
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(v) => s.serialize_some(&format!("{v:?}")),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        Option::<String>::deserialize(d)?.map(|s| s.parse().map_err(D::Error::custom)).transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_round_trip_bit_for_bit() {
        let metrics = EpochMetrics {
            epoch: 2,
            train_loss: 0.1 + 0.2,
            val_loss: Some(std::f64::consts::PI / 3.0),
            val_dice: Some(f64::from_bits(0x3FE5_5555_5555_5557)),
            ..EpochMetrics::default()
        };
        let json = serde_json::to_string(&metrics).unwrap();
        let back: EpochMetrics = serde_json::from_str(&json).unwrap();
        assert_eq!(back.train_loss.to_bits(), metrics.train_loss.to_bits());
        assert_eq!(back, metrics);
    }

    #[test]
    fn early_stop_counts_epochs_without_improvement() {
        let rule = Some(EarlyStop { patience: 2, min_delta: 0.1 });
        let mut state = EarlyStopState::default();
        assert!(!state.update(rule, 1.0));
        assert!(!state.update(rule, 0.95)); // not better by more than 0.1
        assert!(!state.update(rule, 0.5)); // better: counter resets
        assert!(!state.update(rule, 0.45));
        assert!(state.update(rule, 0.44));
        assert!(!EarlyStopState::default().update(None, 1.0));
    }

    #[test]
    fn resume_checks_the_fields_that_shape_the_run() {
        let stored = TrainConfig::petra();
        let longer = TrainConfig { epochs: 60, early_stop: None, ..stored.clone() };
        longer.check_resume(&stored).unwrap();
        let reseeded = TrainConfig { seed: 5, ..stored.clone() };
        let err = reseeded.check_resume(&stored).unwrap_err();
        assert!(matches!(err, TrainError::ResumeMismatch { field: "seed", .. }), "{err}");
        assert!(TrainConfig { batch_size: 0, ..stored.clone() }.validate().is_err());
        assert!(TrainConfig { val_fraction: 1.0, ..stored }.validate().is_err());
    }
}
