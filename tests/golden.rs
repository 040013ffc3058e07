//! Determinism guard: golden digests of one fixed recording and of a U-Net after three training
//! steps. Any change to the simulator, the noise model, the RNG streams, the CNN kernels or the
//! optimiser that alters a single bit fails here, on purpose.
//!
//! **Re-minting.** When a change is *meant* to alter them, run
//! `SCANBENCH_REMINT=1 cargo test -p scanbench --test integration golden -- --nocapture`,
//! paste the printed digests below, rerun `scanbench kpi update` (the KPIs will have moved too)
//! and say in the commit message why the outputs changed.

use scanbench::generate::write_recording;
use scanbench_detectors::nn::{
    Loss, Nhwc, OptimizerConfig, PixelCounts, TrainConfig, Trainable, Trainer, UNet, UNetConfig,
    params_to_bytes,
};
use scanbench_sim::scenario::recipe::{Overrides, Recipe};
use sha2::{Digest, Sha256};

/// sha256 of each file of `corridor_eval` recording 1 (seed 0, 20 frames).
const RECORDING: &[(&str, &str)] = &[
    ("labels.csv", "b841f613ebb179b626333175a19fbb548472c94d95d561402cb3949511f0a68b"),
    ("odometry.csv", "12bf770f1644e7bfdcecc1dfd5fc9ad7bd8a128dbd571f0590a8be0e2a12e3c7"),
    ("pallets.csv", "cf2ee598ca6c791ac45d6946e7b579a0415877a73fec15309dc9862568288216"),
    ("people.csv", "45cd04f9d99bed85a94f7f61d3fbde0b111072329882eaa6bab44315ec4d320e"),
    ("robot_truth.csv", "2798324f12ab6d632a7fd56e8f81ff504b39ec3194d787df95f588d81e49afcb"),
    ("rtls.csv", "7ee291acd2f407a373609e4cf01e19d78612a31c5a4ac2e9b41e0680f4d44008"),
    ("scans.csv", "eea44055311a19d3d7ee6244974656b2f25f885571f80b38f5185a943faf02d0"),
    ("truth_ranges.csv", "de9e528b34fea8bbacbac63b20a6a90e0a79fd63e4c3134181d881faf65fb225"),
];
/// sha256 of the tiny U-Net's safetensors bytes after three Adam steps (seed 0).
const MODEL: &str = "f36013015885fbbdcdcd0566358a75cf1351d0758a41d91e10e199a0439c5223";

fn remint() -> bool {
    std::env::var_os("SCANBENCH_REMINT").is_some()
}

#[test]
fn golden_recording_digests() {
    let recipe = Recipe::builtin("corridor_eval").unwrap();
    let overrides = Overrides { recordings: None, frames_per_recording: Some(20) };
    let scenario = recipe.scenario(0, 1, overrides).unwrap();
    let dir = std::env::temp_dir().join(format!("scanbench-golden-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let meta = write_recording(&scenario, "golden", 1, &dir, || {}).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    if remint() {
        for (file, digest) in &meta.files {
            println!("    (\"{file}\", \"{digest}\"),");
        }
        return;
    }
    assert!(!RECORDING.is_empty(), "no golden digests: re-mint them (see the module docs)");
    for (file, digest) in RECORDING {
        assert_eq!(meta.files.get(*file).map(String::as_str), Some(*digest), "{file} changed");
    }
    assert_eq!(meta.files.len(), RECORDING.len());
}

#[test]
fn golden_model_after_three_steps() {
    let cfg = UNetConfig::tiny();
    let net = UNet::new(cfg, 0).unwrap();
    let train = TrainConfig {
        epochs: 1,
        batch_size: 4,
        val_fraction: 0.0,
        seed: 0,
        loss: Loss::petra(),
        optimizer: OptimizerConfig::adam(1e-3),
        drop_last: false,
        early_stop: None,
    };
    let mut trainer = Trainer::new(net, train).unwrap();
    let n = cfg.input_size_px;
    let mut counts = PixelCounts::default();
    for step in 0..3u64 {
        // A fixed batch of sparse maps with a "leg" label on part of the occupied pixels.
        let mut x = Nhwc::zeros(4, n, n, 1);
        let mut t = Nhwc::zeros(4, n, n, 1);
        for (i, v) in x.data.iter_mut().enumerate() {
            let h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ step;
            if h.is_multiple_of(97) {
                *v = 1.0;
                if h.is_multiple_of(3) {
                    t.data[i] = 1.0;
                }
            }
        }
        trainer.train_batch(&x, &t, &mut counts).unwrap();
    }
    let net = trainer.into_network();
    let bytes = params_to_bytes(net.params(), None).unwrap();
    let digest = format!("{:x}", Sha256::digest(&bytes));
    if remint() {
        println!("const MODEL: &str = \"{digest}\";");
        return;
    }
    assert!(!MODEL.is_empty(), "no golden digest: re-mint it (see the module docs)");
    assert_eq!(digest, MODEL, "the model after three steps changed");
}
