use std::ops::ControlFlow;
use std::path::PathBuf;

use rand::{RngExt, SeedableRng, rngs::StdRng};

use super::*;
use crate::nn::testnet::PixelLinear;
use crate::nn::{
    EarlyStop, InMemoryDataset, Loss, OptimizerConfig, TrainConfig, Trainable, read_checkpoint_meta,
};

/// `len` 4×4 two-channel images, uniform in ±1; target 1 where `0.8 x0 - 0.5 x1 + 0.1 > 0`:
/// separable per pixel, so a per-pixel logistic model can fit it exactly.
fn separable(len: usize, seed: u64) -> InMemoryDataset {
    let mut rng = StdRng::seed_from_u64(seed);
    let pixels = len * 16;
    let input: Vec<f32> = (0..pixels * 2).map(|_| rng.random_range(-1.0f32..1.0)).collect();
    let target =
        input.chunks_exact(2).map(|x| f32::from(0.8 * x[0] - 0.5 * x[1] + 0.1 > 0.0)).collect();
    InMemoryDataset::new(Nhwc::from_vec(len, 4, 4, 2, input), Nhwc::from_vec(len, 4, 4, 1, target))
        .unwrap()
}

fn config(epochs: usize) -> TrainConfig {
    TrainConfig {
        epochs,
        batch_size: 16,
        val_fraction: 0.2,
        seed: 11,
        loss: Loss::BceWithLogits,
        optimizer: OptimizerConfig::adam(0.05),
        ..TrainConfig::petra()
    }
}

/// A fresh folder under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("scanbench-train-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
    fn file(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn bits(net: &impl Trainable) -> Vec<Vec<u32>> {
    net.params().iter().map(|p| p.value.iter().map(|v| v.to_bits()).collect()).collect()
}

#[test]
fn trainer_fits_a_separable_problem() {
    let data = separable(200, 1);
    for loss in [Loss::BceWithLogits, Loss::petra()] {
        let config = TrainConfig { epochs: 15, loss, ..config(15) };
        let mut trainer =
            Trainer::new(PixelLinear::new(2, 1, 3), config).unwrap().with_progress(false);
        let history = trainer.fit(&data).unwrap().to_vec();
        assert_eq!(history.len(), 15);
        let (first, last) = (&history[0], &history[14]);
        assert_eq!((last.train_images, last.val_images), (160, 40));
        assert!(last.val_loss.unwrap() < first.val_loss.unwrap(), "{loss:?}: {history:?}");
        assert!(last.val_accuracy.unwrap() > 0.95, "{loss:?}: {last:?}");
        assert!(last.val_dice.unwrap() > 0.95, "{loss:?}: {last:?}");
    }
}

#[test]
fn last_partial_batch_is_trained_or_dropped() {
    let data = separable(10, 2);
    let base = TrainConfig { epochs: 1, batch_size: 4, val_fraction: 0.0, ..config(1) };
    let mut trainer = Trainer::new(PixelLinear::new(2, 1, 3), base.clone()).unwrap();
    let m = trainer.fit(&data).unwrap()[0].clone();
    assert_eq!((m.steps, m.train_images, m.val_images, m.val_loss), (3, 10, 0, None));
    let dropping = TrainConfig { drop_last: true, ..base.clone() };
    let mut trainer = Trainer::new(PixelLinear::new(2, 1, 3), dropping).unwrap();
    let m = trainer.fit(&data).unwrap()[0].clone();
    assert_eq!((m.steps, m.train_images, trainer.step()), (2, 8, 2));
    let all_dropped = TrainConfig { drop_last: true, batch_size: 11, ..base };
    let mut trainer = Trainer::new(PixelLinear::new(2, 1, 3), all_dropped).unwrap();
    assert!(matches!(
        trainer.fit(&data),
        Err(TrainError::InvalidConfig { field: "drop_last", .. })
    ));
}

/// Trains 2 epochs straight, and 1 epoch + checkpoint + resume (into a differently initialised
/// network) + 1 epoch: parameters, optimiser state and metrics must agree bit for bit.
fn check_resume_is_exact(optimizer: OptimizerConfig) {
    let dir = TempDir::new(&format!("resume-{}", optimizer.slot_names().len()));
    let data = separable(50, 4);
    let config = |epochs| TrainConfig { optimizer, ..config(epochs) };
    let mut straight = Trainer::new(PixelLinear::new(2, 1, 5), config(2)).unwrap();
    straight.fit(&data).unwrap();

    let path = dir.file("latest.safetensors");
    let mut first =
        Trainer::new(PixelLinear::new(2, 1, 5), config(1)).unwrap().checkpoint_to(&path);
    first.fit(&data).unwrap();
    let mut resumed = Trainer::resume(PixelLinear::new(2, 1, 99), config(2), &path).unwrap();
    assert_eq!((resumed.epoch(), resumed.step()), (1, first.step()));
    resumed.fit(&data).unwrap();

    assert_eq!(bits(resumed.network()), bits(straight.network()), "{optimizer:?}");
    assert_eq!(resumed.optimizer(), straight.optimizer(), "{optimizer:?}");
    assert_eq!(resumed.step(), straight.step());
    let timeless = |t: &Trainer<PixelLinear>| {
        t.history().iter().map(EpochMetrics::without_timing).collect::<Vec<_>>()
    };
    assert_eq!(timeless(&resumed), timeless(&straight));
    assert_eq!(
        resumed.history()[0].train_loss.to_bits(),
        straight.history()[0].train_loss.to_bits()
    );
}

#[test]
fn resume_equals_an_uninterrupted_run() {
    check_resume_is_exact(OptimizerConfig::adam(0.05));
    check_resume_is_exact(OptimizerConfig::sgd(0.1, 0.9, true));
    check_resume_is_exact(OptimizerConfig::sgd(0.1, 0.0, false));
}

#[test]
fn checkpoint_is_keras_named_and_leaves_no_temporary_file() {
    let dir = TempDir::new("layout");
    let path = dir.file("ckpt.safetensors");
    let mut trainer = Trainer::new(PixelLinear::new(2, 1, 5), config(1))
        .unwrap()
        .checkpoint_to(&path)
        .with_model_config(serde_json::json!({"preset": "pixel"}));
    trainer.fit(&separable(20, 5)).unwrap();
    let names: Vec<String> = std::fs::read_dir(&dir.0)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["ckpt.safetensors".to_string()]);
    let bytes = std::fs::read(&path).unwrap();
    let file = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut tensors = file.names();
    tensors.sort_unstable();
    let expected = [
        "optimizer/m/pixel/bias",
        "optimizer/m/pixel/kernel",
        "optimizer/v/pixel/bias",
        "optimizer/v/pixel/kernel",
        "pixel/bias",
        "pixel/kernel",
    ];
    assert_eq!(tensors, expected);
    assert_eq!(file.tensor("pixel/kernel").unwrap().shape(), &[2, 1]);
    let meta = read_checkpoint_meta(&path).unwrap();
    assert_eq!((meta.epoch, meta.step, meta.seed, meta.dataset_len), (1, 1, 11, Some(20)));
    assert_eq!(meta.model_config, Some(serde_json::json!({"preset": "pixel"})));
}

#[test]
fn corrupt_or_mismatched_checkpoints_are_clear_errors() {
    let dir = TempDir::new("corrupt");
    let path = dir.file("good.safetensors");
    let mut trainer =
        Trainer::new(PixelLinear::new(2, 1, 5), config(1)).unwrap().checkpoint_to(&path);
    trainer.fit(&separable(20, 6)).unwrap();
    let good = std::fs::read(&path).unwrap();

    let truncated = dir.file("truncated.safetensors");
    std::fs::write(&truncated, &good[..good.len() - 5]).unwrap();
    let garbage = dir.file("garbage.safetensors");
    std::fs::write(&garbage, b"not a checkpoint at all").unwrap();
    for bad in [&truncated, &garbage] {
        let before = std::fs::read(bad).unwrap();
        let err =
            Trainer::resume(PixelLinear::new(2, 1, 5), config(2), bad).map(|_| ()).unwrap_err();
        assert!(matches!(&err, TrainError::CorruptCheckpoint { path, .. } if path == bad), "{err}");
        assert_eq!(std::fs::read(bad).unwrap(), before, "a failed resume must not write");
    }
    let missing =
        Trainer::resume(PixelLinear::new(2, 1, 5), config(2), dir.file("none")).map(|_| ());
    assert!(matches!(missing, Err(TrainError::Io { .. })));

    let wider = Trainer::resume(PixelLinear::new(3, 1, 5), config(2), &path).map(|_| ());
    assert!(matches!(wider, Err(TrainError::CheckpointMismatch { .. })), "{wider:?}");
    let sgd = TrainConfig { optimizer: OptimizerConfig::sgd(0.1, 0.9, false), ..config(2) };
    let other = Trainer::resume(PixelLinear::new(2, 1, 5), sgd, &path).map(|_| ());
    assert!(other.is_err(), "an Adam checkpoint must not resume as SGD");
    let reseeded = TrainConfig { seed: 12, ..config(2) };
    let err = Trainer::resume(PixelLinear::new(2, 1, 5), reseeded, &path).map(|_| ()).unwrap_err();
    assert!(matches!(err, TrainError::ResumeMismatch { field: "seed", .. }), "{err}");

    let mut resumed = Trainer::resume(PixelLinear::new(2, 1, 5), config(2), &path).unwrap();
    let err = resumed.fit(&separable(21, 6)).map(|_| ()).unwrap_err();
    assert!(matches!(err, TrainError::ResumeMismatch { field: "dataset length", .. }), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), good);
}

#[test]
fn early_stop_and_callback_end_the_run() {
    let data = separable(40, 7);
    let frozen = TrainConfig {
        optimizer: OptimizerConfig::sgd(0.0, 0.0, false),
        early_stop: Some(EarlyStop { patience: 2, min_delta: 0.0 }),
        ..config(10)
    };
    let mut trainer = Trainer::new(PixelLinear::new(2, 1, 5), frozen).unwrap();
    let history = trainer.fit(&data).unwrap();
    // Epoch 1 sets the best; epochs 2 and 3 do not improve on it.
    assert_eq!(history.len(), 3);
    assert!(history[2].stopped_early && !history[1].stopped_early);

    let mut trainer = Trainer::new(PixelLinear::new(2, 1, 5), config(10)).unwrap();
    let mut seen = Vec::new();
    let history = trainer
        .fit_with(&data, |m| {
            seen.push(m.epoch);
            if m.epoch == 2 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
        })
        .unwrap();
    assert_eq!(history.len(), 2);
    assert_eq!(seen, vec![1, 2]);
}

#[test]
fn non_finite_loss_is_an_error_and_changes_nothing() {
    let data = separable(10, 8);
    let mut trainer = Trainer::new(PixelLinear::new(2, 1, 5), config(1)).unwrap();
    trainer.network_mut().params_mut()[1].value[0] = f32::NAN;
    let before = bits(trainer.network());
    let err = trainer.fit(&data).map(|_| ()).unwrap_err();
    assert!(matches!(err, TrainError::NonFinite { .. }), "{err}");
    assert_eq!(bits(trainer.network()), before);
    assert_eq!(trainer.step(), 0);
}

#[test]
fn dataset_of_the_wrong_shape_is_an_error() {
    let mut net = PixelLinear::new(2, 1, 5);
    net.declared_input = Some([8, 8, 2]);
    let mut trainer = Trainer::new(net, config(1)).unwrap();
    let err = trainer.fit(&separable(10, 9)).map(|_| ()).unwrap_err();
    assert!(matches!(err, TrainError::ShapeMismatch { .. }), "{err}");
    let empty = InMemoryDataset::new(Nhwc::zeros(0, 4, 4, 2), Nhwc::zeros(0, 4, 4, 1)).unwrap();
    let mut trainer = Trainer::new(PixelLinear::new(2, 1, 5), config(1)).unwrap();
    assert!(matches!(trainer.fit(&empty), Err(TrainError::EmptyDataset { .. })));
}
