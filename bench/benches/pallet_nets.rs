//! Criterion group `cnn`, pallet part: the thesis' two pallet networks on the fast NHWC path
//! (`scanbench_detectors::nn::Sequential`) and, side by side, the same networks in stock
//! candle 0.11 (NCHW `Tensor::conv2d`, `max_pool2d_with_stride`, a matmul head, candle
//! autograd and `candle_nn::SGD`), from the same initial weights.
//!
//! * The Table 5.3 patch network (32×32×3, 2 × conv 3×3×40, max-pool 3/1, FC 64, FC 2):
//!   forward of the 19 proposals of one scan, one training step at batch 32.
//! * The Table 5.4 classifier at the `standard` preset's 125² canvas (conv 10×10×25 valid,
//!   max-pool 5/2, FC 2): forward of one box, one training step at batch 50. Its input is zero
//!   outside the detected box, which the fast path exploits exactly (`nn::conv2d` computes only
//!   the output rows' spans that see a non-zero input; bit-identical to the dense kernel).
//!
//! Biases are seeded non-zero, as a trained net's are ([`with_nonzero_biases`]), so the fast
//! path skips only what it would skip for a trained net.
//! Inputs are synthetic but shaped like the real ones: sparse scan pixels in 3 channels; for
//! the classifier, a 17-pixel box (a pallet face 3 m ahead) on an empty canvas. After the
//! group, the per-image medians and the ratios to stock candle are printed.

use std::hint::black_box;
use std::time::Duration;

use candle_core::{Device, Tensor, Var};
use candle_nn::{Optimizer, SGD};
use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use scanbench_detectors::nn::{
    LayerSpec, Loss, Network, Nhwc, Sequential, SequentialConfig, Trainable,
};
use scanbench_detectors::pallet::{classifier_config, patch_net_config};

use super::cnn::median_ns;
use super::pallets::with_nonzero_biases;

const LR: f32 = 0.03;

/// `n` images `size × size × 3`, zero but for ~30 % of the pixels of the square `box_px` wide
/// at `(y0, x0)`, whose three channels get values in `(0, 1]`.
fn sparse_batch(n: usize, size: usize, y0: usize, x0: usize, box_px: usize, seed: u64) -> Nhwc {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut x = Nhwc::zeros(n, size, size, 3);
    for img in 0..n {
        for y in y0..(y0 + box_px).min(size) {
            for xx in x0..(x0 + box_px).min(size) {
                if rng.random_range(0.0..1.0) < 0.3 {
                    for c in 0..3 {
                        let i = x.idx(img, y, xx, c);
                        x.data[i] = rng.random_range(0.01f32..1.0);
                    }
                }
            }
        }
    }
    x
}

/// One-hot targets `[n, 1, 1, 2]`, alternating classes.
fn targets(n: usize) -> (Nhwc, Vec<u32>) {
    let labels: Vec<u32> = (0..n as u32).map(|i| i % 2).collect();
    let one_hot = labels.iter().flat_map(|&l| if l == 1 { [0.0, 1.0] } else { [1.0, 0.0] });
    (Nhwc::from_vec(n, 1, 1, 2, one_hot.collect()), labels)
}

/// A [`Sequential`] rebuilt in stock candle from the same weights.
struct StockSequential {
    layers: Vec<StockLayer>,
    vars: Vec<Var>,
}

enum StockLayer {
    /// Kernel `[cout, cin, kh, kw]`, bias `[1, cout, 1, 1]`.
    Conv {
        k: Var,
        b: Var,
        pad: usize,
        relu: bool,
    },
    Pool {
        k: usize,
        stride: usize,
    },
    /// Kernel `[h * w * c, units]` over the NHWC-flattened input, bias `[1, units]`.
    Dense {
        k: Var,
        b: Var,
        relu: bool,
    },
}

impl StockSequential {
    fn from_fast(config: &SequentialConfig, net: &Sequential) -> candle_core::Result<Self> {
        let dev = Device::Cpu;
        let (mut layers, mut vars) = (Vec::new(), Vec::new());
        let mut params = net.params().iter();
        for layer in &config.layers {
            match *layer {
                LayerSpec::Conv { k: ks, pad, relu, .. } => {
                    let (k, b) = (params.next().expect("kernel"), params.next().expect("bias"));
                    let kt = Tensor::from_vec(k.value.clone(), k.shape.as_slice(), &dev)?
                        .permute((3, 2, 0, 1))?
                        .contiguous()?;
                    let bt = Tensor::from_vec(b.value.clone(), (1, b.value.len(), 1, 1), &dev)?;
                    let (k, b) = (Var::from_tensor(&kt)?, Var::from_tensor(&bt)?);
                    vars.extend([k.clone(), b.clone()]);
                    let pad = if pad { (ks - 1) / 2 } else { 0 };
                    layers.push(StockLayer::Conv { k, b, pad, relu });
                }
                LayerSpec::MaxPool { k, stride } => layers.push(StockLayer::Pool { k, stride }),
                LayerSpec::Dense { units, relu } => {
                    let (k, b) = (params.next().expect("kernel"), params.next().expect("bias"));
                    let rows = k.value.len() / units;
                    let kt = Tensor::from_vec(k.value.clone(), (rows, units), &dev)?;
                    let bt = Tensor::from_vec(b.value.clone(), (1, units), &dev)?;
                    let (k, b) = (Var::from_tensor(&kt)?, Var::from_tensor(&bt)?);
                    vars.extend([k.clone(), b.clone()]);
                    layers.push(StockLayer::Dense { k, b, relu });
                }
            }
        }
        Ok(Self { layers, vars })
    }

    /// Logits `[n, 2]` of an NCHW batch.
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let mut cur = x.clone();
        let mut flat = false;
        for layer in &self.layers {
            cur = match layer {
                StockLayer::Conv { k, b, pad, relu } => {
                    let y = cur.conv2d(k.as_tensor(), *pad, 1, 1, 1)?.broadcast_add(b)?;
                    if *relu { y.relu()? } else { y }
                }
                StockLayer::Pool { k, stride } => {
                    cur.max_pool2d_with_stride((*k, *k), (*stride, *stride))?
                }
                StockLayer::Dense { k, b, relu } => {
                    if !flat {
                        // NCHW → NHWC, then flatten, to match the fast kernel's layout.
                        cur = cur.permute((0, 2, 3, 1))?.flatten_from(1)?;
                        flat = true;
                    }
                    let y = cur.matmul(k.as_tensor())?.broadcast_add(b)?;
                    if *relu { y.relu()? } else { y }
                }
            };
        }
        Ok(cur)
    }
}

fn to_nchw(x: &Nhwc) -> Tensor {
    Tensor::from_vec(x.data.clone(), (x.n, x.h, x.w, x.c), &Device::Cpu)
        .and_then(|t| t.permute((0, 3, 1, 2)))
        .and_then(|t| t.contiguous())
        .expect("tensor")
}

fn stock_train_step(
    net: &StockSequential,
    opt: &mut SGD,
    x: &Tensor,
    labels: &Tensor,
) -> candle_core::Result<f32> {
    let loss = candle_nn::loss::cross_entropy(&net.forward(x)?, labels)?;
    opt.backward_step(&loss)?;
    loss.to_scalar::<f32>()
}

fn fast_train_step(net: &mut Sequential, x: &Nhwc, t: &Nhwc, grad: &mut Nhwc) -> f64 {
    let logits = net.forward_train(x);
    let loss = Loss::SoftmaxCrossEntropy.compute(logits, t, grad).expect("loss");
    net.zero_grad();
    net.backward(grad);
    for p in net.params_mut() {
        p.value.iter_mut().zip(&p.grad).for_each(|(v, g)| *v -= LR * g);
    }
    loss
}

/// One network's four cases.
struct Case {
    name: &'static str,
    config: SequentialConfig,
    forward: Nhwc,
    train: Nhwc,
}

/// Registers the pallet networks in the `cnn` group.
pub fn group(c: &mut Criterion) {
    let [s, _, _] = patch_net_config(32, 40, 64).input;
    let cases = [
        Case {
            name: "pallet_patch_net_32",
            config: patch_net_config(32, 40, 64),
            forward: sparse_batch(19, s, 4, 2, 24, 11),
            train: sparse_batch(32, s, 4, 2, 24, 12),
        },
        Case {
            name: "pallet_classifier_125",
            config: classifier_config(125, 10, 25, 5),
            forward: sparse_batch(1, 125, 60, 54, 17, 13),
            train: sparse_batch(50, 125, 60, 54, 17, 14),
        },
    ];
    let mut g = c.benchmark_group("cnn");
    let (mut lines, mut unsupported) = (Vec::new(), Vec::new());
    for case in &cases {
        let mut fast = with_nonzero_biases(case.config.clone(), 9);
        let stock = StockSequential::from_fast(&case.config, &fast).expect("stock net");
        let (nf, nt) = (case.forward.n, case.train.n);
        let (t_fast, labels) = targets(nt);
        let a = fast.forward(&case.forward);
        let b = stock
            .forward(&to_nchw(&case.forward))
            .and_then(|t| t.flatten_all())
            .and_then(|t| t.to_vec1::<f32>())
            .expect("stock forward");
        let diff = a.data.iter().zip(&b).map(|(p, q)| (p - q).abs()).fold(0.0f32, f32::max);
        assert!(diff < 1e-3, "{}: fast and stock disagree by {diff}", case.name);

        let fwd = format!("{}_forward_b{nf}", case.name);
        let train = format!("{}_train_b{nt}", case.name);
        g.sampling_mode(SamplingMode::Flat)
            .sample_size(20)
            .warm_up_time(Duration::from_millis(300))
            .measurement_time(Duration::from_secs(2));
        g.throughput(Throughput::Elements(nf as u64));
        g.bench_function(BenchmarkId::new(&fwd, "fast"), |b| {
            b.iter(|| black_box(fast.forward(&case.forward)))
        });
        g.throughput(Throughput::Elements(nt as u64));
        let mut grad = Nhwc::default();
        g.bench_function(BenchmarkId::new(&train, "fast"), |b| {
            b.iter(|| black_box(fast_train_step(&mut fast, &case.train, &t_fast, &mut grad)))
        });
        g.sample_size(10).warm_up_time(Duration::from_millis(1));
        g.throughput(Throughput::Elements(nf as u64));
        let xs = to_nchw(&case.forward);
        g.bench_function(BenchmarkId::new(&fwd, "stock_candle"), |b| {
            b.iter(|| black_box(stock.forward(&xs).expect("stock forward")))
        });
        g.throughput(Throughput::Elements(nt as u64));
        let xt = to_nchw(&case.train);
        let lt = Tensor::new(labels.as_slice(), &Device::Cpu).expect("labels");
        let mut opt = SGD::new(stock.vars.clone(), f64::from(LR)).expect("sgd");
        // candle 0.11 has no backward for a max-pool whose stride differs from its window,
        // which both networks use (3/1 and 5/2): the step fails, and the case is reported so.
        match stock_train_step(&stock, &mut opt, &xt, &lt) {
            Ok(_) => {
                g.bench_function(BenchmarkId::new(&train, "stock_candle"), |b| {
                    b.iter(|| {
                        black_box(stock_train_step(&stock, &mut opt, &xt, &lt).expect("step"))
                    })
                });
            }
            Err(e) => {
                let why = e.to_string().lines().next().unwrap_or_default().to_string();
                unsupported.push((train.clone(), why))
            }
        }
        lines.push((fwd, nf));
        lines.push((train, nt));
    }
    g.finish();
    for (id, why) in unsupported {
        println!("cnn {id}: stock candle cannot train this network: {why}");
    }
    for (id, n) in lines {
        let per = |variant: &str| median_ns(&format!("cnn/{id}/{variant}")).map(|ns| ns / n as f64);
        match (per("fast"), per("stock_candle")) {
            (Some(f), Some(s)) => println!(
                "cnn {id}: fast {:.3} ms/image ({:.0} images/s), stock candle {:.3} ms/image, ratio {:.1}x",
                f / 1e6,
                1e9 / f,
                s / 1e6,
                s / f
            ),
            (Some(f), None) => {
                println!("cnn {id}: fast {:.3} ms/image ({:.0} images/s)", f / 1e6, 1e9 / f)
            }
            _ => {}
        }
    }
}
