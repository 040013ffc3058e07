//! Training one of the experiment's CNNs, and calibrating its absolute threshold on its own
//! held-out split (never on the test set).

use super::labels::SparseMaps;
use super::preset::PresetConfig;
use anyhow::Context;
use scanbench_detectors::nn::{
    EpochMetrics, OptimizerConfig, TrainConfig, Trainer, UNet, split_indices,
};
use scanbench_detectors::petra::{GridMap, calibrate_absolute_threshold, sigmoid_map};
use std::time::Instant;

/// A trained CNN with what the report says of it.
#[derive(Debug, Clone)]
pub struct TrainedCnn {
    /// Name in the report (`CNN_KIO`, …).
    pub name: String,
    /// The network.
    pub net: UNet,
    /// Absolute probability threshold calibrated on the held-out split of its own labels.
    pub threshold: f32,
    /// Per-epoch loss, pixel accuracy and Dice.
    pub history: Vec<EpochMetrics>,
    /// Training pairs.
    pub train_pairs: usize,
    /// Held-out pairs.
    pub val_pairs: usize,
    /// Share of label pixels in its training labels.
    pub label_fraction: f64,
    /// Wall time of training, seconds.
    pub train_s: f64,
}

/// The training configuration of the preset.
pub fn train_config(cfg: &PresetConfig, seed: u64) -> TrainConfig {
    TrainConfig {
        epochs: cfg.schedule.epochs,
        batch_size: cfg.schedule.batch_size,
        val_fraction: cfg.schedule.val_fraction,
        seed,
        loss: cfg.schedule.loss,
        optimizer: OptimizerConfig::adam(cfg.schedule.learning_rate),
        drop_last: false,
        early_stop: None,
    }
}

/// Trains a fresh U-Net of the preset on `data` (its seeded 80/20 split), then calibrates the
/// threshold on the held-out part.
pub fn train_cnn(
    name: &str,
    data: &SparseMaps,
    cfg: &PresetConfig,
    seed: u64,
    progress: bool,
) -> anyhow::Result<TrainedCnn> {
    anyhow::ensure!(
        data.pairs().len() >= 2,
        "{name}: only {} training pairs; the preset's sets are too small to train on",
        data.pairs().len()
    );
    let started = Instant::now();
    let mut net = UNet::new(cfg.unet, seed).with_context(|| format!("{name}: U-Net"))?;
    net.set_sparse_input(true);
    set_prior_bias(&mut net, data.label_fraction())?;
    let tc = train_config(cfg, seed);
    let mut trainer = Trainer::new(net, tc.clone())?.with_progress(progress);
    trainer.fit(data).with_context(|| format!("training {name}"))?;
    let history = trainer.history().to_vec();
    let mut net = trainer.into_network();
    let (train, val) = split_indices(data.pairs().len(), tc.val_fraction, tc.seed)?;
    let threshold =
        calibrate(&mut net, data, &val).with_context(|| format!("{name}: threshold"))?;
    Ok(TrainedCnn {
        name: name.to_string(),
        net,
        threshold,
        history,
        train_pairs: train.len(),
        val_pairs: val.len(),
        label_fraction: data.label_fraction(),
        train_s: started.elapsed().as_secs_f64(),
    })
}

/// Starts the head at the labels' base rate, `bias = logit(share of label pixels)` (the prior
/// initialisation of Lin et al., "Focal Loss", 2017) instead of Keras' zero bias. With a zero
/// bias every pixel starts at probability 0.5, the batch Dice is dominated by the 99 % of
/// background pixels, and small U-Nets at a high learning rate often collapse to an all-zero or
/// all-one output that the saturated sigmoid cannot leave.
fn set_prior_bias(net: &mut UNet, label_fraction: f64) -> anyhow::Result<()> {
    use scanbench_detectors::nn::Trainable;
    let p = label_fraction.clamp(1e-4, 0.5);
    let bias = net.params_mut().last_mut().context("U-Net without parameters")?;
    anyhow::ensure!(bias.name.ends_with("/bias"), "last U-Net parameter is {}", bias.name);
    bias.value.fill((p / (1.0 - p)).ln() as f32);
    Ok(())
}

fn calibrate(net: &mut UNet, data: &SparseMaps, val: &[usize]) -> anyhow::Result<f32> {
    let mut maps: Vec<(GridMap, GridMap)> = Vec::with_capacity(val.len());
    for &i in val {
        let input = data.input_map(i);
        let logits = net.try_forward(&input.to_nhwc())?;
        let prob = sigmoid_map(&GridMap::from_nhwc(&logits, input.size_px)?);
        maps.push((prob, data.target_map(i)));
    }
    let refs: Vec<(&GridMap, &GridMap)> = maps.iter().map(|(p, l)| (p, l)).collect();
    Ok(calibrate_absolute_threshold(&refs)?)
}

/// Pixel-level agreement of a CNN's thresholded output with exact labels on a test set.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct PixelScores {
    /// Predicted leg pixels that are exact leg pixels.
    pub precision: Option<f64>,
    /// Exact leg pixels predicted.
    pub recall: Option<f64>,
    /// Hard Dice.
    pub dice: Option<f64>,
}

/// Scores `cnn` pixel by pixel against the exact labels of `data` (thresholded at its
/// calibrated threshold).
pub fn pixel_scores(cnn: &TrainedCnn, data: &SparseMaps) -> anyhow::Result<PixelScores> {
    let mut net = cnn.net.clone();
    let (mut tp, mut fp, mut fn_) = (0u64, 0u64, 0u64);
    for i in 0..data.pairs().len() {
        let input = data.input_map(i);
        let logits = net.try_forward(&input.to_nhwc())?;
        let prob = sigmoid_map(&GridMap::from_nhwc(&logits, input.size_px)?);
        let label = data.target_map(i);
        for (&p, &l) in prob.cells.iter().zip(&label.cells) {
            match (p > cnn.threshold, l > 0.5) {
                (true, true) => tp += 1,
                (true, false) => fp += 1,
                (false, true) => fn_ += 1,
                (false, false) => {}
            }
        }
    }
    let ratio = |a: u64, b: u64| (b > 0).then(|| a as f64 / b as f64);
    Ok(PixelScores {
        precision: ratio(tp, tp + fp),
        recall: ratio(tp, tp + fn_),
        dice: ratio(2 * tp, 2 * tp + fp + fn_),
    })
}
