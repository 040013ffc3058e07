//! The fast U-Net trained end to end through the [`Trainer`]: it learns to find legs in
//! synthetic occupancy maps, and training is bit-identical on 1 and 2 threads.

use rand::{RngExt, SeedableRng, rngs::StdRng};

use super::{
    Dataset, InMemoryDataset, Loss, Nhwc, OptimizerConfig, PixelCounts, TrainConfig, Trainable,
    Trainer, UNet, UNetConfig, gather_batch,
};

/// Sets the pixel nearest to `(row, col)` in a `size`² image, when inside.
fn plot(img: &mut [f32], size: usize, row: f32, col: f32) {
    let (r, c) = (row.round(), col.round());
    if r >= 0.0 && c >= 0.0 && (r as usize) < size && (c as usize) < size {
        img[r as usize * size + c as usize] = 1.0;
    }
}

/// `count` binary `size`² occupancy maps: 2-3 walls (1-pixel lines, 20-60 px long, any
/// direction) and 1-2 people, each a pair of legs drawn as filled discs of radius 2 px, 6-10 px
/// apart. The target marks the leg pixels only, so a model must tell discs from lines.
fn synthetic_maps(count: usize, size: usize, seed: u64) -> InMemoryDataset {
    let mut rng = StdRng::seed_from_u64(seed);
    let px = size * size;
    let (mut inputs, mut targets) = (vec![0.0f32; count * px], vec![0.0f32; count * px]);
    for (input, target) in inputs.chunks_exact_mut(px).zip(targets.chunks_exact_mut(px)) {
        for _ in 0..rng.random_range(2..=3) {
            let (r0, c0) = (rng.random_range(0.0..size as f32), rng.random_range(0.0..size as f32));
            let (len, dir) =
                (rng.random_range(20.0f32..60.0), rng.random_range(0.0..std::f32::consts::TAU));
            for s in 0..(len * 4.0) as usize {
                let t = s as f32 / 4.0;
                plot(input, size, r0 + t * dir.sin(), c0 + t * dir.cos());
            }
        }
        for _ in 0..rng.random_range(1..=2) {
            let margin = 8.0;
            let centre = (
                rng.random_range(margin..size as f32 - margin),
                rng.random_range(margin..size as f32 - margin),
            );
            let (half_gap, dir) =
                (rng.random_range(3.0f32..5.0), rng.random_range(0.0..std::f32::consts::PI));
            for sign in [-1.0, 1.0] {
                let (lr, lc) = (
                    centre.0 + sign * half_gap * dir.sin(),
                    centre.1 + sign * half_gap * dir.cos(),
                );
                for dr in -2i32..=2 {
                    for dc in -2i32..=2 {
                        if dr * dr + dc * dc <= 4 {
                            let (r, c) = (lr + dr as f32, lc + dc as f32);
                            plot(input, size, r, c);
                            plot(target, size, r, c);
                        }
                    }
                }
            }
        }
    }
    let (inputs, targets) = (
        Nhwc::from_vec(count, size, size, 1, inputs),
        Nhwc::from_vec(count, size, size, 1, targets),
    );
    InMemoryDataset::new(inputs, targets).expect("shapes agree")
}

/// Dice of the pixel-local baseline "every occupied pixel is a leg" on `indices`.
fn occupied_is_leg_dice(data: &InMemoryDataset, indices: &[usize]) -> f64 {
    let px = data.input_shape().iter().product::<usize>();
    let mut counts = PixelCounts::default();
    for &i in indices {
        let logits: Vec<f32> = data.inputs().data[i * px..(i + 1) * px]
            .iter()
            .map(|&v| if v > 0.5 { 1.0 } else { -1.0 })
            .collect();
        let target = data.targets().data[i * px..(i + 1) * px].to_vec();
        let [h, w, c] = data.input_shape();
        counts
            .accumulate(&Nhwc::from_vec(1, h, w, c, logits), &Nhwc::from_vec(1, h, w, c, target))
            .unwrap();
    }
    counts.dice().unwrap()
}

/// Validation Dice the tiny U-Net must beat after 5 epochs on 320 maps (256 train, 64 val),
/// trained with PeTra's loss (negative Dice, smoothing 1) and Adam at lr 1e-2, batch 8.
/// Measured over network seeds 1-5: 0.97-0.99 after 5 epochs (0.87, 0.11, 0.66, 0.20, 0.21 after
/// the first). The pixel-local baseline "every occupied pixel is a leg" scores 0.465 on the
/// validation maps, so the floor demands the network tell discs from lines. Caveat: with soft Dice
/// from scratch a too-small step (lr 3e-3, seed 1) can collapse to "no leg anywhere"; lr 1e-2
/// did not on any seed tried.
const VAL_DICE_FLOOR: f64 = 0.90;

#[test]
fn the_fast_unet_learns_to_find_legs() {
    let data = synthetic_maps(320, 64, 2024);
    let config = TrainConfig {
        epochs: 5,
        batch_size: 8,
        val_fraction: 0.2,
        seed: 3,
        loss: Loss::petra(),
        optimizer: OptimizerConfig::adam(1e-2),
        ..TrainConfig::petra()
    };
    let net = UNet::new(UNetConfig::tiny(), 1).unwrap();
    let mut trainer = Trainer::new(net, config.clone()).unwrap().with_progress(false);
    let history = trainer.fit(&data).unwrap().to_vec();
    let (_, val) = super::split_indices(data.len(), config.val_fraction, config.seed).unwrap();
    let baseline = occupied_is_leg_dice(&data, &val);
    let last = history.last().unwrap();
    let dice = last.val_dice.unwrap();
    eprintln!(
        "U-Net tiny: val Dice per epoch {:?}, baseline (occupied = leg) {baseline:.3}, {:.0} images/s",
        history.iter().map(|m| m.val_dice.unwrap()).collect::<Vec<_>>(),
        last.train_images_per_s
    );
    assert!(dice > VAL_DICE_FLOOR && dice > baseline + 0.2, "val Dice {dice}, baseline {baseline}");
    assert!(last.val_loss.unwrap() < history[0].val_loss.unwrap());
}

/// Three Adam steps of the tiny U-Net on a batch of 4 inside a rayon pool of `threads`.
fn weights_after_three_steps(threads: usize) -> Vec<Vec<u32>> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let data = synthetic_maps(8, 64, 5);
        let config = TrainConfig {
            batch_size: 4,
            optimizer: OptimizerConfig::adam(1e-2),
            ..TrainConfig::petra()
        };
        let mut trainer = Trainer::new(UNet::new(UNetConfig::tiny(), 9).unwrap(), config).unwrap();
        let (mut input, mut target) = (Nhwc::default(), Nhwc::default());
        let mut counts = PixelCounts::default();
        for step in 0..3 {
            let batch: Vec<usize> = (0..4).map(|i| (step * 4 + i) % 8).collect();
            gather_batch(&data, &batch, &mut input, &mut target).unwrap();
            trainer.train_batch(&input, &target, &mut counts).unwrap();
        }
        let net = trainer.into_network();
        net.params().iter().map(|p| p.value.iter().map(|v| v.to_bits()).collect()).collect()
    })
}

#[test]
fn same_seed_same_weights_on_one_and_two_threads() {
    let (one, two) = (weights_after_three_steps(1), weights_after_three_steps(2));
    let initial = UNet::new(UNetConfig::tiny(), 9).unwrap();
    let moved = initial
        .params()
        .iter()
        .zip(&one)
        .any(|(p, w)| p.value.iter().map(|v| v.to_bits()).ne(w.iter().copied()));
    assert!(moved, "training changed no weight");
    assert!(one == two, "weights differ between 1 and 2 threads");
}
