//! `scanbench experiment pallets`: the EMARO thesis' pallet pipeline on simulated S3000 scans.
//!
//! 1. simulate `pallet_scans` (one scan per pose, a pallet ahead in 60 % of them) with exact
//!    truth boxes of each pallet's visible returns;
//! 2. split it 70/30 by scan; train the patch detector (Table 5.3) on the training scans'
//!    proposals labelled by overlap, with ±90° rotations; AP on the held-out 30 %;
//! 3. cross-validate the box classifier (Table 5.4) with k folds drawn by scan, without the
//!    original's train/test leak;
//! 4. run detector + tracker over `pallet_tracks` (one and two pallets, 3 paths each, 40
//!    frames): the frame each pallet is confirmed, false tracks, the pose error for docking,
//!    and the processing time of each 40-frame path.

pub mod data;
pub mod preset;
pub mod report;
pub mod tracking;
pub mod train;

pub use preset::{Preset, PresetConfig};

use crate::experiment::stage::Stage;
use anyhow::Context;
use rand::seq::SliceRandom;
use rand::{SeedableRng, rngs::StdRng};
use scanbench_detectors::nn::derive_seed;
use scanbench_detectors::pallet::PalletDetector;
use std::path::PathBuf;
use std::time::Instant;

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Sizes.
    pub preset: PresetConfig,
    /// Seed of the data, splits and weights.
    pub seed: u64,
    /// Output folder.
    pub out: PathBuf,
    /// Progress output.
    pub progress: bool,
}

/// The headline numbers (the KPIs `scanbench kpi` guards).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Headline {
    /// Detector AP at IoU 0.5 on the held-out scans.
    pub detector_ap50: Option<f64>,
    /// Detector AP at IoU 0.3.
    pub detector_ap30: Option<f64>,
    /// AP at IoU 0.5 of detector + classifier (the pipeline the tracker is fed from).
    pub pipeline_ap50: Option<f64>,
    /// AP at IoU 0.3 of detector + classifier.
    pub pipeline_ap30: Option<f64>,
    /// Classifier accuracy of the first k (pooled over its folds).
    pub kfold_accuracy: Option<f64>,
    /// Share of the tracking paths' pallets that were confirmed.
    pub confirmed_share: f64,
    /// Mean frame of confirmation over confirmed pallets.
    pub mean_confirm_frame: Option<f64>,
    /// False tracks over all paths.
    pub false_tracks: usize,
    /// Mean position error when each pallet's track is confirmed, cm (the docking decision).
    pub mean_pos_err_confirm_cm: Option<f64>,
    /// Mean yaw error at confirmation, degrees.
    pub mean_yaw_err_confirm_deg: Option<f64>,
    /// Mean position error at the end of each followed pallet's path, cm.
    pub mean_pos_err_end_cm: Option<f64>,
    /// Mean yaw error at the end, degrees.
    pub mean_yaw_err_end_deg: Option<f64>,
}

/// Everything a run produced.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Headline numbers.
    pub headline: Headline,
    /// Wall time, seconds.
    pub wall_s: f64,
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// Runs the experiment and writes its report into `opts.out`.
pub fn run(opts: &Options) -> anyhow::Result<Outcome> {
    let cfg = &opts.preset;
    cfg.validate()?;
    let started = Instant::now();
    let stage = Stage { progress: opts.progress, started };
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("creating {}", opts.out.display()))?;
    let img = cfg.detector.image;

    stage.say("simulating pallet_scans");
    let bar = stage.bar("pallet_scans");
    let scans = data::simulate(
        "pallet_scans",
        opts.seed,
        cfg.scans.recordings,
        cfg.scans.frames,
        cfg.scans.frames.unwrap_or(1).max(1),
        &img,
        &bar,
    )?;
    bar.finish_and_clear();
    let frames: Vec<&data::PalletFrame> = scans.iter().filter_map(|r| r.frames.first()).collect();
    let mut order: Vec<usize> = (0..frames.len()).collect();
    let mut rng = StdRng::seed_from_u64(derive_seed(opts.seed, 0x5B17, 0));
    order.shuffle(&mut rng);
    let n_test = ((frames.len() as f64) * cfg.schedule.test_fraction).round() as usize;
    anyhow::ensure!(
        n_test >= 1 && n_test < frames.len(),
        "pallet_scans: {} scans cannot be split {:.0}/{:.0}",
        frames.len(),
        100.0 * (1.0 - cfg.schedule.test_fraction),
        100.0 * cfg.schedule.test_fraction
    );
    let (mut test_idx, mut train_idx) = (order[..n_test].to_vec(), order[n_test..].to_vec());
    test_idx.sort_unstable();
    train_idx.sort_unstable();
    let train: Vec<&data::PalletFrame> = train_idx.iter().map(|&i| frames[i]).collect();
    let test: Vec<&data::PalletFrame> = test_idx.iter().map(|&i| frames[i]).collect();

    stage.say(&format!("training the detector on {} scans", train.len()));
    let (detector, counts, mut epochs) =
        train::train_detector(&train, cfg, opts.seed, opts.progress)?;
    let train::DetectorScores { ap50, ap30, .. } = train::detector_ap(&detector, &test)?;
    stage.say(&format!("detector AP@0.5 {} on {} held-out scans", report::fmt(ap50), test.len()));

    stage.say("classifier k-fold");
    let (folds, clf_epochs) = train::classifier_kfold(&frames, cfg, opts.seed, opts.progress)?;
    epochs.extend(clf_epochs);

    stage.say("training the classifier stage on the detector's training scans");
    let (classifier, stage_epochs) =
        train::train_classifier(&train, cfg, opts.seed, opts.progress)?;
    epochs.extend(stage_epochs);
    let pipeline = PalletDetector { classifier: Some(classifier), ..detector.clone() };
    let train::DetectorScores { ap50: pipeline_ap50, ap30: pipeline_ap30, .. } =
        train::detector_ap(&pipeline, &test)?;

    stage.say("simulating pallet_tracks and tracking");
    let bar = stage.bar("pallet_tracks");
    let paths = data::simulate(
        "pallet_tracks",
        opts.seed,
        cfg.tracks.recordings,
        cfg.tracks.frames,
        1,
        &img,
        &bar,
    )?;
    bar.finish_and_clear();
    let detector_only = tracking::run_tracking(&detector, &paths, cfg.tracker);
    let tracking = tracking::run_tracking(&pipeline, &paths, cfg.tracker);

    let first_k = cfg.classifier.folds.first().copied();
    let kfold_accuracy = first_k.and_then(|k| {
        let rows: Vec<_> = folds.iter().filter(|f| f.k == k).collect();
        let test: usize = rows.iter().map(|f| f.test).sum();
        (test > 0).then(|| rows.iter().map(|f| f.correct).sum::<usize>() as f64 / test as f64)
    });
    let n_pallets = tracking.pallets.len();
    let confirmed: Vec<_> = tracking.pallets.iter().filter_map(|p| p.confirmed_frame).collect();
    let headline = Headline {
        detector_ap50: ap50,
        detector_ap30: ap30,
        pipeline_ap50,
        pipeline_ap30,
        kfold_accuracy,
        confirmed_share: confirmed.len() as f64 / n_pallets.max(1) as f64,
        mean_confirm_frame: mean(confirmed.iter().map(|&f| f as f64)),
        false_tracks: tracking.paths.iter().map(|p| p.false_tracks).sum(),
        mean_pos_err_confirm_cm: mean(tracking.pallets.iter().filter_map(|p| p.pos_err_confirm_cm)),
        mean_yaw_err_confirm_deg: mean(
            tracking.pallets.iter().filter_map(|p| p.yaw_err_confirm_deg),
        ),
        mean_pos_err_end_cm: mean(tracking.pallets.iter().filter_map(|p| p.pos_err_end_cm)),
        mean_yaw_err_end_deg: mean(tracking.pallets.iter().filter_map(|p| p.yaw_err_end_deg)),
    };
    let wall_s = started.elapsed().as_secs_f64();
    report::write(&report::Inputs {
        out: &opts.out,
        cfg,
        seed: opts.seed,
        counts,
        n_train: train.len(),
        n_test: test.len(),
        n_test_with_pallet: test.iter().filter(|f| !f.truth_boxes().is_empty()).count(),
        epochs: &epochs,
        folds: &folds,
        tracking: &tracking,
        detector_only: &detector_only,
        headline: &headline,
        wall_s,
    })?;
    stage.say(&format!("report: {}", opts.out.join("report.md").display()));
    Ok(Outcome { headline, wall_s })
}

#[cfg(test)]
mod tests;
