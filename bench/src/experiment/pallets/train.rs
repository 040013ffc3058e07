//! Training the patch detector on labelled proposals and the box classifier with k-fold
//! cross-validation; the detector's AP on the held-out scans.

use super::data::PalletFrame;
use super::preset::PresetConfig;
use crate::score::pallets as score;
use anyhow::Context;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng, rngs::StdRng};
use scanbench_detectors::nn::{
    InMemoryDataset, Loss, Nhwc, OptimizerConfig, Sequential, TrainConfig, Trainer, derive_seed,
};
use scanbench_detectors::pallet::{
    PalletClassifier, PalletDetector, PxBox, ScanImage, ScoredBox, classifier_config,
    classifier_input, crop_batch, patch_net_config, propose, softmax_p1,
};
use serde::Serialize;

/// A proposal labelled for training.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Labelled {
    /// Box in the (rotated) image.
    pub bbox: PxBox,
    /// Pallet (true) or background.
    pub pallet: bool,
}

/// Counts of the detector's training samples.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SampleCounts {
    /// Positives: proposals with IoU in [0.6, 1] and the truth boxes themselves.
    pub positives: usize,
    /// Negatives overlapping a pallet by IoU in [0.1, 0.3].
    pub near_negatives: usize,
    /// Background proposals (IoU < 0.1), a seeded sample per scan.
    pub background: usize,
}

/// The labelled proposals of one (rotated) image.
fn label_image(
    boxes: &[PxBox],
    truth: &[PxBox],
    background_per_scan: usize,
    rng: &mut StdRng,
    counts: &mut SampleCounts,
) -> Vec<Labelled> {
    let mut out: Vec<Labelled> =
        truth.iter().map(|&bbox| Labelled { bbox, pallet: true }).collect();
    counts.positives += truth.len();
    let mut background = Vec::new();
    for &b in boxes {
        let iou = truth.iter().map(|t| t.iou(&b)).fold(0.0, f64::max);
        if iou >= 0.6 {
            out.push(Labelled { bbox: b, pallet: true });
            counts.positives += 1;
        } else if (0.1..=0.3).contains(&iou) {
            out.push(Labelled { bbox: b, pallet: false });
            counts.near_negatives += 1;
        } else if iou < 0.1 {
            background.push(b);
        }
    }
    for _ in 0..background_per_scan.min(background.len()) {
        let k = rng.random_range(0..background.len());
        out.push(Labelled { bbox: background.swap_remove(k), pallet: false });
        counts.background += 1;
    }
    out
}

/// The detector's training set from `frames`: each scan's proposals labelled by overlap, and
/// for scans with a pallet the ±90° rotated images as well (the thesis' augmentation).
pub fn detector_dataset(
    frames: &[&PalletFrame],
    cfg: &PresetConfig,
    seed: u64,
) -> anyhow::Result<(InMemoryDataset, SampleCounts)> {
    let d = &cfg.detector;
    let mut rng = StdRng::seed_from_u64(derive_seed(seed, 0x9A11, 0));
    let mut counts = SampleCounts::default();
    let (mut inputs, mut targets) = (Vec::new(), Vec::new());
    let patch = d.patch;
    for f in frames {
        let image = ScanImage::from_scan(&f.scan, &d.image);
        let boxes = propose(&f.scan, &d.image, &d.proposals);
        let truth = f.truth_boxes();
        let turns: &[i32] = if truth.is_empty() { &[0] } else { &[0, 1, 3] };
        for &q in turns {
            let img = image.rotated(q);
            let rb: Vec<PxBox> = boxes.iter().map(|b| b.rotated(img.size, q)).collect();
            let rt: Vec<PxBox> = truth.iter().map(|b| b.rotated(img.size, q)).collect();
            let labelled =
                label_image(&rb, &rt, cfg.schedule.background_per_scan, &mut rng, &mut counts);
            let bxs: Vec<PxBox> = labelled.iter().map(|l| l.bbox).collect();
            inputs.extend(crop_batch(&img, &bxs, patch).data);
            for l in &labelled {
                targets.extend(if l.pallet { [0.0, 1.0] } else { [1.0, 0.0] });
            }
        }
    }
    let n = targets.len() / 2;
    anyhow::ensure!(n >= 2 && counts.positives > 0, "too few detector samples ({n})");
    let ds = InMemoryDataset::new(
        Nhwc::from_vec(n, patch, patch, 3, inputs),
        Nhwc::from_vec(n, 1, 1, 2, targets),
    )?;
    Ok((ds, counts))
}

/// Per-epoch row of the training report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpochRow {
    /// Which network.
    pub net: String,
    /// Epoch from 1.
    pub epoch: usize,
    /// Mean training loss.
    pub train_loss: f64,
    /// Training accuracy.
    pub train_accuracy: Option<f64>,
    /// Validation loss.
    pub val_loss: Option<f64>,
    /// Validation accuracy.
    pub val_accuracy: Option<f64>,
}

/// An SGD schedule (momentum 0.9).
#[derive(Debug, Clone, Copy)]
struct Sgd {
    epochs: usize,
    batch_size: usize,
    learning_rate: f64,
}

fn train_net(
    name: &str,
    net: Sequential,
    data: &InMemoryDataset,
    sgd: Sgd,
    seed: u64,
    progress: bool,
) -> anyhow::Result<(Sequential, Vec<EpochRow>)> {
    let tc = TrainConfig {
        epochs: sgd.epochs,
        batch_size: sgd.batch_size,
        val_fraction: 0.1,
        seed,
        loss: Loss::SoftmaxCrossEntropy,
        optimizer: OptimizerConfig::sgd(sgd.learning_rate, 0.9, false),
        drop_last: false,
        early_stop: None,
    };
    let mut trainer = Trainer::new(net, tc)?.with_progress(progress);
    trainer.fit(data).with_context(|| format!("training {name}"))?;
    let rows = trainer
        .history()
        .iter()
        .map(|h| EpochRow {
            net: name.to_string(),
            epoch: h.epoch,
            train_loss: h.train_loss,
            train_accuracy: h.train_accuracy,
            val_loss: h.val_loss,
            val_accuracy: h.val_accuracy,
        })
        .collect();
    Ok((trainer.into_network(), rows))
}

/// Trains the patch detector on `train` scans.
pub fn train_detector(
    train: &[&PalletFrame],
    cfg: &PresetConfig,
    seed: u64,
    progress: bool,
) -> anyhow::Result<(PalletDetector, SampleCounts, Vec<EpochRow>)> {
    let (data, counts) = detector_dataset(train, cfg, seed)?;
    let p = cfg.patch_net;
    let net = Sequential::new(patch_net_config(cfg.detector.patch, p.filters, p.hidden), seed)?;
    let s = cfg.schedule;
    let sgd = Sgd {
        epochs: s.detector_epochs,
        batch_size: s.detector_batch,
        learning_rate: s.detector_lr,
    };
    let (net, rows) = train_net("detector", net, &data, sgd, seed, progress)?;
    Ok((PalletDetector { net, config: cfg.detector, classifier: None }, counts, rows))
}

fn pixel_box(b: &PxBox) -> score::PixelBox {
    score::PixelBox { x_min: b.x0, y_min: b.y0, x_max: b.x1, y_max: b.y1 }
}

/// The detector on the held-out scans.
#[derive(Debug, Clone)]
pub struct DetectorScores {
    /// Detections per scan.
    pub detections: Vec<Vec<ScoredBox>>,
    /// Box AP at IoU 0.5.
    pub ap50: Option<f64>,
    /// Box AP at IoU 0.3.
    pub ap30: Option<f64>,
}

/// Detections on every frame, and the box AP (`crate::score::pallets::box_ap`, area under the
/// PR curve) at IoU 0.5 and 0.3 against the truth boxes.
pub fn detector_ap(det: &PalletDetector, test: &[&PalletFrame]) -> anyhow::Result<DetectorScores> {
    use rayon::prelude::*;
    let dets: Vec<Vec<ScoredBox>> = test.par_iter().map(|f| det.detect(&f.scan)).collect();
    let images: Vec<score::PalletImage> = test
        .iter()
        .zip(&dets)
        .map(|(f, d)| score::PalletImage {
            truth: f.truth_boxes().iter().map(pixel_box).collect(),
            detections: d
                .iter()
                .map(|s| score::ScoredBox { bbox: pixel_box(&s.bbox), score: s.score as f32 })
                .collect(),
        })
        .collect();
    let ap50 = score::box_ap(&images, 0.5)?.ap;
    let ap30 = score::box_ap(&images, 0.3)?.ap;
    Ok(DetectorScores { detections: dets, ap50, ap30 })
}

/// One fold's result.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FoldRow {
    /// k.
    pub k: usize,
    /// Fold index.
    pub fold: usize,
    /// Test samples.
    pub test: usize,
    /// Correct test predictions.
    pub correct: usize,
    /// Accuracy.
    pub accuracy: f64,
}

/// The classifier's samples: per scan the truth boxes (positives) and one background proposal
/// (negative), each as the image masked to the box, resampled to the canvas. Returns the
/// samples' scan indices too (folds are drawn by scan, so no scan is on both sides).
pub fn classifier_samples(
    frames: &[&PalletFrame],
    cfg: &PresetConfig,
    seed: u64,
) -> (Nhwc, Nhwc, Vec<usize>) {
    let c = cfg.classifier.canvas;
    let img_cfg = cfg.detector.image;
    let mut rng = StdRng::seed_from_u64(derive_seed(seed, 0xC1A5, 0));
    let (mut inputs, mut targets, mut scan_of) = (Vec::new(), Vec::new(), Vec::new());
    for (si, f) in frames.iter().enumerate() {
        let image = ScanImage::from_scan(&f.scan, &img_cfg);
        let truth = f.truth_boxes();
        let boxes = propose(&f.scan, &img_cfg, &cfg.detector.proposals);
        let background: Vec<PxBox> =
            boxes.into_iter().filter(|b| truth.iter().all(|t| t.iou(b) < 0.1)).collect();
        let mut chosen: Vec<(PxBox, bool)> = truth.iter().map(|&b| (b, true)).collect();
        if !background.is_empty() {
            chosen.push((background[rng.random_range(0..background.len())], false));
        }
        for (b, pallet) in chosen {
            let mut buf = vec![0.0f32; c * c * 3];
            classifier_input(&image, &b, c, &mut buf);
            inputs.extend(buf);
            targets.extend(if pallet { [0.0, 1.0] } else { [1.0, 0.0] });
            scan_of.push(si);
        }
    }
    let n = scan_of.len();
    (Nhwc::from_vec(n, c, c, 3, inputs), Nhwc::from_vec(n, 1, 1, 2, targets), scan_of)
}

fn subset(x: &Nhwc, idx: &[usize]) -> Nhwc {
    let len = x.h * x.w * x.c;
    let mut data = Vec::with_capacity(idx.len() * len);
    for &i in idx {
        data.extend_from_slice(&x.data[i * len..][..len]);
    }
    Nhwc::from_vec(idx.len(), x.h, x.w, x.c, data)
}

/// The classifier stage of the pipeline, trained on the k-fold's kind of samples from the
/// detector's training scans (the held-out scans stay unseen by both stages). Adding the
/// detector's own boxes on those scans as samples, as the thesis trains it, was tried on seeds
/// 0-2 of the `ci` preset and did not help (later confirmations, as many false tracks).
pub fn train_classifier(
    frames: &[&PalletFrame],
    cfg: &PresetConfig,
    seed: u64,
    progress: bool,
) -> anyhow::Result<(PalletClassifier, Vec<EpochRow>)> {
    let (x, y, _) = classifier_samples(frames, cfg, seed);
    let data = InMemoryDataset::new(x, y)?;
    let c = &cfg.classifier;
    let net = Sequential::new(
        classifier_config(c.canvas, c.kernel, c.filters, c.pool),
        derive_seed(seed, 0xC1A5, 1),
    )?;
    let sgd = Sgd { epochs: c.epochs, batch_size: c.batch_size, learning_rate: c.learning_rate };
    let (net, rows) = train_net("classifier stage", net, &data, sgd, seed, progress)?;
    Ok((PalletClassifier { net, canvas: c.canvas, threshold: c.threshold }, rows))
}

/// k-fold cross-validation of the classifier for each k of the preset. Folds are drawn over
/// scans (seeded), every fold's model is trained on the other k − 1 folds only: unlike the
/// original (`find(Indices~=1)` in every fold), no test sample is ever trained on.
pub fn classifier_kfold(
    frames: &[&PalletFrame],
    cfg: &PresetConfig,
    seed: u64,
    progress: bool,
) -> anyhow::Result<(Vec<FoldRow>, Vec<EpochRow>)> {
    let (x, y, scan_of) = classifier_samples(frames, cfg, seed);
    let n_scans = frames.len();
    let mut order: Vec<usize> = (0..n_scans).collect();
    let mut rng = StdRng::seed_from_u64(derive_seed(seed, 0xF01D, 0));
    order.shuffle(&mut rng);
    let mut fold_of_scan = vec![0usize; n_scans];
    let c = &cfg.classifier;
    let (mut rows, mut epochs) = (Vec::new(), Vec::new());
    for &k in &c.folds {
        anyhow::ensure!(k >= 2 && k <= n_scans, "k-fold with k = {k} over {n_scans} scans");
        for (pos, &s) in order.iter().enumerate() {
            fold_of_scan[s] = pos % k;
        }
        for fold in 0..k {
            let (test, train): (Vec<usize>, Vec<usize>) =
                (0..scan_of.len()).partition(|&i| fold_of_scan[scan_of[i]] == fold);
            let data = InMemoryDataset::new(subset(&x, &train), subset(&y, &train))?;
            let net = Sequential::new(
                classifier_config(c.canvas, c.kernel, c.filters, c.pool),
                derive_seed(seed, k as u64, fold as u64),
            )?;
            let name = format!("classifier k={k} fold {}", fold + 1);
            let sgd =
                Sgd { epochs: c.epochs, batch_size: c.batch_size, learning_rate: c.learning_rate };
            let (net, hist) = train_net(&name, net, &data, sgd, seed, progress)?;
            if fold == 0 {
                epochs.extend(hist);
            }
            let probs = softmax_p1(&net.try_forward(&subset(&x, &test))?);
            let correct = test
                .iter()
                .zip(&probs)
                .filter(|&(&i, &p)| (p >= 0.5) == (y.data[2 * i + 1] > 0.5))
                .count();
            let accuracy = correct as f64 / test.len().max(1) as f64;
            if progress {
                // One line a fold: bars are hidden when stderr is not a terminal, and a fold of
                // the `standard` preset takes minutes.
                eprintln!(
                    "  k = {k}, fold {}/{k}: {:.2} % of {}",
                    fold + 1,
                    100.0 * accuracy,
                    test.len()
                );
            }
            rows.push(FoldRow { k, fold: fold + 1, test: test.len(), correct, accuracy });
        }
    }
    Ok((rows, epochs))
}
