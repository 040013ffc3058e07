//! The [`Trainer`]: fits any [`Network`] to a [`Dataset`] with a seeded split, seeded
//! per-epoch shuffles, batching, per-epoch metrics, atomic checkpoints and exact resume.
//!
//! Everything the trainer itself does is sequential and seeded, so a run is a function of the
//! seed, the data and the network's (deterministic) passes: train 2 epochs, or 1 epoch,
//! checkpoint, resume and 1 more, and the weights agree bit for bit.
//!
//! ```no_run
//! # fn demo<N: scanbench_detectors::nn::Network>(net: N, data: scanbench_detectors::nn::InMemoryDataset)
//! # -> Result<(), scanbench_detectors::nn::TrainError> {
//! use scanbench_detectors::nn::{TrainConfig, Trainer};
//! let config = TrainConfig { epochs: 5, batch_size: 16, ..TrainConfig::petra() };
//! let mut trainer = Trainer::new(net, config)?.checkpoint_to("run/latest.safetensors");
//! for epoch in trainer.fit(&data)? {
//!     println!("epoch {}: val Dice {:?}", epoch.epoch, epoch.val_dice);
//! }
//! # Ok(()) }
//! ```

use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::checkpoint::{CHECKPOINT_FORMAT, CheckpointMeta, load_checkpoint, save_checkpoint};
use super::dataset::{Dataset, epoch_order, gather_batch, split_indices};
use super::metrics::PixelCounts;
use super::optim::Optimizer;
use super::train_config::{EarlyStopState, EpochMetrics, TrainConfig};
use super::train_error::{Result, TrainError, check_shape};
use super::{Network, Nhwc};

/// Loss and pixel counts of a set of batches.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Evaluation {
    /// Image-weighted mean of the batch losses (`None` for an empty set).
    pub loss: Option<f64>,
    /// Thresholded pixel counts.
    pub counts: PixelCounts,
    /// Images evaluated.
    pub images: usize,
}

/// Trains one network; owns it, its optimiser and the run's bookkeeping.
pub struct Trainer<N: Network> {
    net: N,
    config: TrainConfig,
    optimizer: Optimizer,
    epoch: usize,
    step: u64,
    history: Vec<EpochMetrics>,
    early_stop: EarlyStopState,
    dataset_len: Option<usize>,
    checkpoint_path: Option<PathBuf>,
    model_config: Option<serde_json::Value>,
    show_progress: bool,
    input: Nhwc,
    target: Nhwc,
    grad: Nhwc,
}

impl<N: Network> Trainer<N> {
    /// A fresh run: the network as given, a zero optimiser state, epoch 0.
    pub fn new(net: N, config: TrainConfig) -> Result<Self> {
        config.validate()?;
        let optimizer = Optimizer::new(config.optimizer, net.params())?;
        Ok(Self {
            net,
            config,
            optimizer,
            epoch: 0,
            step: 0,
            history: Vec::new(),
            early_stop: EarlyStopState::default(),
            dataset_len: None,
            checkpoint_path: None,
            model_config: None,
            show_progress: true,
            input: Nhwc::default(),
            target: Nhwc::default(),
            grad: Nhwc::default(),
        })
    }

    /// Continues the run checkpointed at `path` with `net` (whose parameters are overwritten)
    /// under `config`, which must agree with the stored one except for `epochs` and
    /// `early_stop`. A checkpoint that is corrupt or does not fit is an error; nothing is
    /// written.
    pub fn resume(net: N, config: TrainConfig, path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let mut trainer = Self::new(net, config)?;
        let slot_names = trainer.config.optimizer.slot_names();
        let loaded = load_checkpoint(path, trainer.net.params(), slot_names)?;
        trainer.config.check_resume(&loaded.meta.train_config)?;
        let meta = loaded.meta;
        for (p, value) in trainer.net.params_mut().iter_mut().zip(loaded.values) {
            p.value = value;
        }
        trainer.optimizer.slots = loaded.slots;
        trainer.optimizer.set_iterations(meta.step);
        trainer.epoch = meta.epoch;
        trainer.step = meta.step;
        trainer.history = meta.history;
        trainer.early_stop = meta.early_stop;
        trainer.dataset_len = meta.dataset_len;
        trainer.model_config = meta.model_config;
        Ok(trainer)
    }

    /// Writes a checkpoint to `path` after every epoch (atomically).
    pub fn checkpoint_to(mut self, path: impl Into<PathBuf>) -> Self {
        self.checkpoint_path = Some(path.into());
        self
    }

    /// Shows (default) or hides the progress bar. It is hidden anyway when stderr is not a
    /// terminal or the `CI` environment variable is set.
    pub fn with_progress(mut self, show: bool) -> Self {
        self.show_progress = show;
        self
    }

    /// Stores the network's configuration in every checkpoint (e.g. a serialised `UNetConfig`).
    pub fn with_model_config(mut self, config: serde_json::Value) -> Self {
        self.model_config = Some(config);
        self
    }

    /// The network.
    pub fn network(&self) -> &N {
        &self.net
    }

    /// The network, mutably (e.g. for inference between epochs).
    pub fn network_mut(&mut self) -> &mut N {
        &mut self.net
    }

    /// Ends the run, returning the network.
    pub fn into_network(self) -> N {
        self.net
    }

    /// The optimiser and its state.
    pub fn optimizer(&self) -> &Optimizer {
        &self.optimizer
    }

    /// The optimiser, mutably (e.g. to change the learning rate).
    pub fn optimizer_mut(&mut self) -> &mut Optimizer {
        &mut self.optimizer
    }

    /// The configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// Epochs completed.
    pub fn epoch(&self) -> usize {
        self.epoch
    }

    /// Optimiser steps taken.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// Metrics of every completed epoch.
    pub fn history(&self) -> &[EpochMetrics] {
        &self.history
    }

    /// One optimiser step on one batch: forward, loss, backward, update. Returns the loss and
    /// adds the batch's pixel counts to `counts`. On a non-finite loss or gradient nothing is
    /// updated.
    pub fn train_batch(
        &mut self,
        input: &Nhwc,
        target: &Nhwc,
        counts: &mut PixelCounts,
    ) -> Result<f64> {
        self.net.zero_grad();
        let logits = self.net.forward_train(input);
        let loss = self.config.loss.compute(logits, target, &mut self.grad)?;
        counts.accumulate(logits, target)?;
        self.net.backward(&self.grad);
        self.optimizer.step(self.net.params_mut())?;
        self.step += 1;
        Ok(loss)
    }

    /// Loss and pixel counts of the samples `indices` in batches of the configured size, with
    /// the inference pass.
    pub fn evaluate(&mut self, data: &dyn Dataset, indices: &[usize]) -> Result<Evaluation> {
        let mut eval = Evaluation::default();
        let mut loss_sum = 0.0;
        for batch in indices.chunks(self.config.batch_size) {
            gather_batch(data, batch, &mut self.input, &mut self.target)?;
            let logits = self.net.forward(&self.input);
            loss_sum += self.config.loss.compute(&logits, &self.target, &mut self.grad)?
                * batch.len() as f64;
            eval.counts.accumulate(&logits, &self.target)?;
            eval.images += batch.len();
        }
        eval.loss = (eval.images > 0).then(|| loss_sum / eval.images as f64);
        Ok(eval)
    }

    /// Trains up to `config.epochs` epochs (continuing a resumed run), returning the history.
    /// A run that early stopping ended stays ended, also when resumed with more epochs.
    pub fn fit(&mut self, data: &dyn Dataset) -> Result<&[EpochMetrics]> {
        self.fit_with(data, |_| ControlFlow::Continue(()))
    }

    /// [`Trainer::fit`] with a callback after every epoch (after its checkpoint is written);
    /// returning `ControlFlow::Break(())` ends the run there.
    pub fn fit_with(
        &mut self,
        data: &dyn Dataset,
        mut on_epoch: impl FnMut(&EpochMetrics) -> ControlFlow<()>,
    ) -> Result<&[EpochMetrics]> {
        if let Some(len) = self.dataset_len
            && len != data.len()
        {
            return Err(TrainError::ResumeMismatch {
                field: "dataset length",
                checkpoint: len.to_string(),
                config: data.len().to_string(),
            });
        }
        if data.is_empty() {
            return Err(TrainError::EmptyDataset { what: "the training dataset".into() });
        }
        if let Some(shape) = self.net.input_shape() {
            check_shape("trainer: dataset input vs network input", &shape, &data.input_shape())?;
        }
        self.dataset_len = Some(data.len());
        let (train, val) = split_indices(data.len(), self.config.val_fraction, self.config.seed)?;
        if self.config.drop_last && train.len() < self.config.batch_size {
            return Err(TrainError::InvalidConfig {
                field: "drop_last",
                reason: format!(
                    "would drop every batch: {} training samples, batch size {}",
                    train.len(),
                    self.config.batch_size
                ),
            });
        }
        while self.epoch < self.config.epochs && !self.early_stop.stopped {
            let metrics = self.run_epoch(data, &train, &val)?;
            if let Some(path) = self.checkpoint_path.clone() {
                self.save_checkpoint(&path)?;
            }
            if on_epoch(&metrics).is_break() {
                break;
            }
        }
        Ok(&self.history)
    }

    fn run_epoch(
        &mut self,
        data: &dyn Dataset,
        train: &[usize],
        val: &[usize],
    ) -> Result<EpochMetrics> {
        let started = Instant::now();
        let order = epoch_order(train, self.config.seed, self.epoch);
        let bar = self.progress_bar(order.len());
        let (mut counts, mut loss_sum, mut images, steps_before) =
            (PixelCounts::default(), 0.0, 0usize, self.step);
        for batch in order.chunks(self.config.batch_size) {
            if self.config.drop_last && batch.len() < self.config.batch_size {
                break;
            }
            let (mut input, mut target) =
                (std::mem::take(&mut self.input), std::mem::take(&mut self.target));
            gather_batch(data, batch, &mut input, &mut target)?;
            let loss = self.train_batch(&input, &target, &mut counts);
            (self.input, self.target) = (input, target);
            loss_sum += loss? * batch.len() as f64;
            images += batch.len();
            bar.inc(batch.len() as u64);
            bar.set_message(format!("loss {:.4}", loss_sum / images as f64));
        }
        let train_s = started.elapsed().as_secs_f64();
        bar.finish_and_clear();
        let eval = self.evaluate(data, val)?;
        self.epoch += 1;
        let train_loss = loss_sum / images as f64; // images > 0: `fit` checks it
        let monitored = eval.loss.unwrap_or(train_loss);
        let stopped_early = self.early_stop.update(self.config.early_stop, monitored);
        let metrics = EpochMetrics {
            epoch: self.epoch,
            steps: self.step - steps_before,
            train_images: images,
            train_loss,
            train_accuracy: counts.accuracy(),
            train_dice: counts.dice(),
            val_images: eval.images,
            val_loss: eval.loss,
            val_accuracy: eval.counts.accuracy(),
            val_dice: eval.counts.dice(),
            duration_s: started.elapsed().as_secs_f64(),
            train_images_per_s: if train_s > 0.0 { images as f64 / train_s } else { 0.0 },
            stopped_early,
        };
        self.history.push(metrics.clone());
        Ok(metrics)
    }

    fn progress_bar(&self, images: usize) -> ProgressBar {
        let visible = self.show_progress
            && std::io::stderr().is_terminal()
            && std::env::var_os("CI").is_none();
        if !visible {
            return ProgressBar::hidden();
        }
        let bar = ProgressBar::with_draw_target(Some(images as u64), ProgressDrawTarget::stderr());
        let template = "{prefix} [{bar:30}] {pos}/{len} images, {per_sec}, eta {eta} {msg}";
        if let Ok(style) = ProgressStyle::with_template(template) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(format!("epoch {}/{}", self.epoch + 1, self.config.epochs));
        bar
    }

    /// The run state as checkpoint metadata.
    pub fn checkpoint_meta(&self) -> CheckpointMeta {
        CheckpointMeta {
            format: CHECKPOINT_FORMAT,
            epoch: self.epoch,
            step: self.step,
            seed: self.config.seed,
            dataset_len: self.dataset_len,
            train_config: self.config.clone(),
            model_config: self.model_config.clone(),
            history: self.history.clone(),
            early_stop: self.early_stop,
        }
    }

    /// Writes a checkpoint of the current state to `path` (atomically).
    pub fn save_checkpoint(&self, path: &Path) -> Result<()> {
        save_checkpoint(path, self.net.params(), &self.optimizer, &self.checkpoint_meta())
    }
}

#[cfg(test)]
#[path = "trainer_tests.rs"]
mod tests;
