//! Criterion group `cnn`: the PeTra U-Net (256², 490,993 parameters) on the fast NHWC path of
//! `scanbench_detectors::nn` and, side by side, the same network in stock candle 0.11 (NCHW,
//! `candle_nn::Conv2d`, candle autograd, `candle_nn::SGD`), from the same initial weights.
//!
//! Cases: forward at batch 1 (inference) and one training step at batch 16 (forward, negative
//! Dice with smoothing 1 on the whole batch, backward, SGD). Stock candle is slow (≈0.3 s per
//! forward, seconds per image in training), so its sample counts are the minimum and its
//! training step uses a smaller batch (throughput is reported per image, so images/s compare).
//! Every case samples flat (the same iteration count per sample): 30 samples for the forward
//! passes, 10 (criterion's minimum) for the training steps and for stock candle.
//! After the group, the medians are read back and the ratios to stock candle printed.

use std::hint::black_box;
use std::time::Duration;

use candle_core::{Device, Tensor, Var};
use candle_nn::{Conv2d, Conv2dConfig, Module, Optimizer, SGD};
use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use scanbench_detectors::nn::{
    DiceReduction, Network, Nhwc, Trainable, UNet, UNetConfig, dice_loss,
};

const SIZE: usize = 256;
const TRAIN_BATCH: usize = 16;
/// Stock candle trains at ~0.5 images/s: a 16-image step would take half a minute per sample.
const STOCK_TRAIN_BATCH: usize = 2;
const LR: f32 = 0.01;

/// Synthetic occupancy maps: a few wall segments and leg discs, ~1 % of pixels set; targets
/// are the leg pixels.
fn synthetic_batch(n: usize, seed: u64) -> (Nhwc, Nhwc) {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut x = Nhwc::zeros(n, SIZE, SIZE, 1);
    let mut t = Nhwc::zeros(n, SIZE, SIZE, 1);
    for img in 0..n {
        for _ in 0..4 {
            let (y0, x0) = (rng.random_range(0.0..SIZE as f32), rng.random_range(0.0..SIZE as f32));
            let (dy, dx) = (rng.random_range(-1.0f32..1.0), rng.random_range(-1.0f32..1.0));
            for s in 0..120 {
                let (y, xx) = (y0 + dy * s as f32, x0 + dx * s as f32);
                if (0.0..SIZE as f32).contains(&y) && (0.0..SIZE as f32).contains(&xx) {
                    let i = x.idx(img, y as usize, xx as usize, 0);
                    x.data[i] = 1.0;
                }
            }
        }
        for _ in 0..4 {
            let (cy, cx) = (rng.random_range(4..SIZE - 4), rng.random_range(4..SIZE - 4));
            for (oy, ox) in [(0, 0), (0, 1), (1, 0), (1, 1), (-1, 0), (0, -1), (2, 1), (1, 2)] {
                let i = x.idx(img, (cy as isize + oy) as usize, (cx as isize + ox) as usize, 0);
                x.data[i] = 1.0;
                t.data[i] = 1.0;
            }
        }
    }
    (x, t)
}

/// The same U-Net in stock candle (NCHW), weights copied from a fast [`UNet`].
struct StockUNet {
    convs: Vec<Conv2d>,
    vars: Vec<Var>,
    cfg: UNetConfig,
}

impl StockUNet {
    fn from_fast(net: &UNet) -> candle_core::Result<Self> {
        let (mut convs, mut vars) = (Vec::new(), Vec::new());
        for pair in net.params().chunks(2) {
            let s = &pair[0].shape;
            let k =
                Tensor::from_vec(pair[0].value.clone(), (s[0], s[1], s[2], s[3]), &Device::Cpu)?
                    .permute((3, 2, 0, 1))?
                    .contiguous()?;
            let (kv, bv) = (
                Var::from_tensor(&k)?,
                Var::from_tensor(&Tensor::new(pair[1].value.as_slice(), &Device::Cpu)?)?,
            );
            let cfg = Conv2dConfig { padding: (s[0] - 1) / 2, ..Default::default() };
            convs.push(Conv2d::new(kv.as_tensor().clone(), Some(bv.as_tensor().clone()), cfg));
            vars.push(kv);
            vars.push(bv);
        }
        Ok(Self { convs, vars, cfg: *net.config() })
    }

    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let (p, d) = (self.cfg.pool, self.cfg.depth);
        let mut cur = x.clone();
        let mut skips = Vec::new();
        let mut i = 0;
        for l in 0..d {
            cur = self.convs[i].forward(&cur)?.relu()?;
            cur = self.convs[i + 1].forward(&cur)?.relu()?;
            i += 2;
            if l + 1 < d {
                skips.push(cur.clone());
                cur = cur.max_pool2d(p)?;
            }
        }
        for l in (0..d - 1).rev() {
            let (_, _, h, w) = skips[l].dims4()?;
            let up = cur.upsample_nearest2d(h, w)?;
            cur = Tensor::cat(&[&up, &skips[l]], 1)?;
            cur = self.convs[i].forward(&cur)?.relu()?;
            cur = self.convs[i + 1].forward(&cur)?.relu()?;
            i += 2;
        }
        self.convs[i].forward(&cur)
    }
}

fn to_nchw(x: &Nhwc) -> Tensor {
    Tensor::from_vec(x.data.clone(), (x.n, x.c, x.h, x.w), &Device::Cpu).expect("tensor") // c == 1
}

fn stock_train_step(
    net: &StockUNet,
    opt: &mut SGD,
    x: &Tensor,
    t: &Tensor,
) -> candle_core::Result<f32> {
    let s = candle_nn::ops::sigmoid(&net.forward(x)?)?;
    let inter = (&s * t)?.sum_all()?;
    let denom = ((s.sum_all()? + t.sum_all()?)? + 1.0)?;
    let loss = ((inter * 2.0)? + 1.0)?.div(&denom)?.neg()?;
    opt.backward_step(&loss)?;
    loss.to_scalar::<f32>()
}

fn fast_train_step(net: &mut UNet, x: &Nhwc, t: &Nhwc, grad: &mut Nhwc) -> f64 {
    let logits = net.forward_train(x);
    let loss = dice_loss(logits, t, 1.0, DiceReduction::Batch, grad).expect("dice");
    net.zero_grad();
    net.backward(grad);
    for p in net.params_mut() {
        p.value.iter_mut().zip(&p.grad).for_each(|(v, g)| *v -= LR * g);
    }
    loss
}

/// Median of a finished benchmark, from criterion's `estimates.json`.
pub(crate) fn median_ns(id: &str) -> Option<f64> {
    // `cargo bench` runs this binary from the package folder; its target folder is the one
    // holding the binary (`<target>/release/deps/suite-*`) unless CARGO_TARGET_DIR says.
    let root =
        std::env::var_os("CARGO_TARGET_DIR").map(std::path::PathBuf::from).or_else(|| {
            let exe = std::env::current_exe().ok()?;
            exe.ancestors().nth(3).map(std::path::Path::to_path_buf)
        })?;
    let path = root.join("criterion").join(id).join("new").join("estimates.json");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).ok()?).ok()?;
    v["median"]["point_estimate"].as_f64()
}

/// Registers the `cnn` group.
pub fn group(c: &mut Criterion) {
    let cfg = UNetConfig::petra();
    let mut fast = UNet::new(cfg, 7).expect("U-Net");
    let stock = StockUNet::from_fast(&fast).expect("stock U-Net");
    let (x1, _) = synthetic_batch(1, 1);
    let (x16, t16) = synthetic_batch(TRAIN_BATCH, 2);
    // Sanity: both compute the same network.
    let a = fast.forward(&x1);
    let b = stock
        .forward(&to_nchw(&x1))
        .and_then(|t| t.flatten_all())
        .and_then(|t| t.to_vec1::<f32>())
        .expect("stock");
    let diff = a.data.iter().zip(&b).map(|(p, q)| (p - q).abs()).fold(0.0f32, f32::max);
    assert!(diff < 1e-3, "fast and stock U-Nets disagree by {diff}");

    let mut g = c.benchmark_group("cnn");
    // Flat sampling with few samples: a linear sweep of 100 samples would run a 0.2 s training
    // step thousands of times (and stock candle's 4 s step for hours).
    g.sampling_mode(SamplingMode::Flat).sample_size(30);
    g.throughput(Throughput::Elements(1));
    g.bench_function(BenchmarkId::new("unet256_forward_b1", "fast"), |b| {
        b.iter(|| black_box(fast.forward(&x1)))
    });
    fast.set_sparse_input(false);
    g.bench_function(BenchmarkId::new("unet256_forward_b1", "fast_dense_input"), |b| {
        b.iter(|| black_box(fast.forward(&x1)))
    });
    fast.set_sparse_input(true);
    g.sample_size(10);
    g.throughput(Throughput::Elements(TRAIN_BATCH as u64));
    let mut grad = Nhwc::default();
    g.bench_function(BenchmarkId::new("unet256_train_b16", "fast"), |b| {
        b.iter(|| black_box(fast_train_step(&mut fast, &x16, &t16, &mut grad)))
    });

    g.sample_size(10)
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_secs(1));
    g.throughput(Throughput::Elements(1));
    let xs = to_nchw(&x1);
    g.bench_function(BenchmarkId::new("unet256_forward_b1", "stock_candle"), |b| {
        b.iter(|| black_box(stock.forward(&xs).expect("stock forward")))
    });
    g.throughput(Throughput::Elements(STOCK_TRAIN_BATCH as u64));
    let (xb, tb) = synthetic_batch(STOCK_TRAIN_BATCH, 3);
    let (xs, ts) = (to_nchw(&xb), to_nchw(&tb));
    let mut opt = SGD::new(stock.vars.clone(), LR as f64).expect("sgd");
    g.bench_function(BenchmarkId::new("unet256_train_b16", "stock_candle_b2"), |b| {
        b.iter(|| black_box(stock_train_step(&stock, &mut opt, &xs, &ts).expect("stock step")))
    });
    g.finish();

    let per_image = |id: &str, n: usize| median_ns(id).map(|ns| ns / n as f64);
    for (case, fast_id, n_fast, stock_id, n_stock) in [
        ("forward b1", "cnn/unet256_forward_b1/fast", 1, "cnn/unet256_forward_b1/stock_candle", 1),
        (
            "forward b1 (dense input)",
            "cnn/unet256_forward_b1/fast_dense_input",
            1,
            "cnn/unet256_forward_b1/stock_candle",
            1,
        ),
        (
            "train step",
            "cnn/unet256_train_b16/fast",
            TRAIN_BATCH,
            "cnn/unet256_train_b16/stock_candle_b2",
            STOCK_TRAIN_BATCH,
        ),
    ] {
        if let (Some(f), Some(s)) = (per_image(fast_id, n_fast), per_image(stock_id, n_stock)) {
            println!(
                "cnn {case}: fast {:.3} ms/image ({:.1} images/s), stock candle {:.1} ms/image ({:.2} images/s), ratio {:.1}x",
                f / 1e6,
                1e9 / f,
                s / 1e6,
                1e9 / s,
                s / f
            );
        }
    }
}
