//! The U-Net: sizes and names, the fused graph against a plain composition of the standalone
//! layers, finite differences through the whole network, and thread-count determinism.
#![allow(clippy::needless_range_loop, clippy::type_complexity)]

use super::util::*;
use crate::nn::unet::{LOW_FIRST, Layer};
use crate::nn::{
    Conv2dSpec, Network, Nhwc, Padding, Param, PoolSpec, Trainable, UNet, UNetConfig,
    concat_channels, concat_channels_backward, conv2d, conv2d_backward, max_pool,
    max_pool_backward, upsample_nearest, upsample_nearest_backward,
};

#[test]
fn petra_preset_has_490_993_keras_named_parameters() {
    let cfg = UNetConfig::petra();
    assert_eq!(cfg.num_params(), 490_993);
    let net = UNet::new(cfg, 1).expect("net");
    assert_eq!(net.num_params(), 490_993);
    let names: Vec<_> = net.params().iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names[0], "conv2d_1/kernel");
    assert_eq!(names[37], "conv2d_19/bias");
    assert_eq!(net.params()[20].shape, vec![3, 3, 192, 64]);
    assert_eq!(net.params()[36].shape, vec![1, 1, 8, 1]);
    // Glorot-uniform bound of conv2d_1: sqrt(6 / (9 * (1 + 8))) = sqrt(2/27).
    let lim = (2.0f32 / 27.0).sqrt();
    assert!(net.params()[0].value.iter().all(|v| v.abs() <= lim));
    assert!(net.params()[0].value.iter().any(|v| v.abs() > 0.8 * lim));
    assert!(net.params()[1].value.iter().all(|&v| v == 0.0));
    assert!(UNetConfig { input_size_px: 100, ..cfg }.validate().is_err());
    assert!(UNetConfig { pool: 1, ..cfg }.validate().is_err());
    assert!(UNet::new(UNetConfig { depth: 0, ..cfg }, 1).is_err());
}

#[test]
fn wrongly_shaped_inputs_are_errors() {
    let mut net = UNet::new(UNetConfig::tiny(), 1).expect("net");
    assert!(net.try_forward(&Nhwc::zeros(1, 32, 64, 1)).is_err());
    assert!(net.try_forward(&Nhwc::zeros(0, 64, 64, 1)).is_err());
    assert!(net.try_backward(&Nhwc::zeros(1, 64, 64, 1)).is_err(), "backward without forward");
    net.try_forward_train(&Nhwc::zeros(2, 64, 64, 1)).expect("forward");
    assert!(net.try_backward(&Nhwc::zeros(1, 64, 64, 1)).is_err());
}

/// The U-Net written as a plain chain of the standalone layers; returns the logits and, given
/// a logit gradient, every parameter gradient.
fn reference(
    cfg: &UNetConfig,
    p: &[Param],
    x: &Nhwc,
    glogits: Option<&Nhwc>,
) -> (Nhwc, Vec<Vec<f32>>) {
    let spec = |i: usize, relu: bool| {
        let s = &p[2 * i].shape;
        Conv2dSpec { kh: s[0], kw: s[1], cin: s[2], cout: s[3], padding: Padding::Same, relu }
    };
    let pool = PoolSpec { k: cfg.pool, stride: cfg.pool };
    // Tape of (conv index, input, output) and the pooled/upsampled intermediates.
    let mut convs: Vec<(usize, Nhwc, Nhwc)> = Vec::new();
    let conv = |i: usize, input: Nhwc, relu: bool, convs: &mut Vec<(usize, Nhwc, Nhwc)>| {
        let out =
            conv2d(&input, &p[2 * i].value, &p[2 * i + 1].value, &spec(i, relu)).expect("conv");
        convs.push((i, input, out.clone()));
        out
    };
    let (mut cur, mut skips, mut ci) = (x.clone(), Vec::new(), 0);
    for l in 0..cfg.depth {
        cur = conv(ci, cur, true, &mut convs);
        cur = conv(ci + 1, cur, true, &mut convs);
        ci += 2;
        if l + 1 < cfg.depth {
            skips.push(cur.clone());
            cur = max_pool(&cur, pool).expect("pool");
        }
    }
    for l in (0..cfg.depth - 1).rev() {
        let up = upsample_nearest(&cur, cfg.pool).expect("up");
        let cat = if LOW_FIRST {
            concat_channels(&up, &skips[l])
        } else {
            concat_channels(&skips[l], &up)
        };
        cur = conv(ci, cat.expect("cat"), true, &mut convs);
        cur = conv(ci + 1, cur, true, &mut convs);
        ci += 2;
    }
    let logits = conv(ci, cur, false, &mut convs);
    let mut grads: Vec<Vec<f32>> = p.iter().map(|q| vec![0.0; q.len()]).collect();
    let Some(g) = glogits else { return (logits, grads) };
    // Backward, in reverse: conv tape entries pop in order; pools/upsamples recomputed.
    let mut back = |g: &Nhwc, grads: &mut Vec<Vec<f32>>| {
        let (i, input, out) = convs.pop().expect("tape");
        let (mut gk, mut gb) =
            (std::mem::take(&mut grads[2 * i]), std::mem::take(&mut grads[2 * i + 1]));
        let relu = i != cfg.num_convs() - 1;
        let gi =
            conv2d_backward(&input, &p[2 * i].value, &spec(i, relu), &out, g, &mut gk, &mut gb)
                .expect("grad");
        grads[2 * i] = gk;
        grads[2 * i + 1] = gb;
        gi
    };
    let mut g = back(g, &mut grads);
    let mut skip_grads = vec![None; cfg.depth - 1];
    for l in 0..cfg.depth - 1 {
        g = back(&g, &mut grads);
        let gcat = back(&g, &mut grads);
        let first = if LOW_FIRST { gcat.c - skips[l].c } else { skips[l].c };
        let (g1, g2) = concat_channels_backward(&gcat, first).expect("split");
        let (gup, gskip) = if LOW_FIRST { (g1, g2) } else { (g2, g1) };
        skip_grads[l] = Some(gskip);
        g = upsample_nearest_backward(&gup, cfg.pool).expect("up grad");
    }
    for l in (0..cfg.depth).rev() {
        if l + 1 < cfg.depth {
            let pooled = max_pool(&skips[l], pool).expect("pool");
            let mut gp = max_pool_backward(&skips[l], &pooled, &g, pool).expect("pool grad");
            let gs = skip_grads[l].take().expect("skip grad");
            gp.data.iter_mut().zip(&gs.data).for_each(|(a, b)| *a += b);
            g = gp;
        }
        g = back(&g, &mut grads);
        g = back(&g, &mut grads);
    }
    (logits, grads)
}

fn occupancy(n: usize, size: usize, seed: u64) -> Nhwc {
    let v = rand_vec(n * size * size, seed);
    Nhwc::from_vec(n, size, size, 1, v.iter().map(|&u| if u > 0.9 { 1.0 } else { 0.0 }).collect())
}

fn perturb_biases(net: &mut UNet, seed: u64) {
    // Non-zero biases so no layer is dead at initialisation and every path is exercised.
    for (i, p) in net.params_mut().iter_mut().enumerate() {
        if p.name.ends_with("/bias") {
            p.value = rand_vec(p.len(), seed + i as u64).iter().map(|v| 0.1 * v).collect();
        }
    }
}

#[test]
fn fused_unet_equals_the_plain_layer_composition() {
    for (cfg, n) in [
        (UNetConfig::tiny(), 2),
        (UNetConfig { depth: 2, pool: 2, input_size_px: 12, ..UNetConfig::tiny() }, 1),
    ] {
        let mut net = UNet::new(cfg, 9).expect("net");
        perturb_biases(&mut net, 10);
        let x = occupancy(n, cfg.input_size_px, 11);
        let logits = net.try_forward_train(&x).expect("forward").clone();
        let g = Nhwc { data: rand_vec(logits.len(), 12), ..logits.clone() };
        net.try_backward(&g).expect("backward");
        let (want, grads) = reference(&cfg, net.params(), &x, Some(&g));
        assert_close("logits", &logits.data, &want.data, 1e-4);
        for (p, gw) in net.params().iter().zip(&grads) {
            assert_close(&p.name, &p.grad, gw, 2e-4);
        }
    }
}

/// First argmax of every pooling window and channel.
fn pool_argmax(x: &Nhwc, s: PoolSpec) -> Vec<u32> {
    let (ho, wo) = s.out_size(x.h, x.w).expect("fits");
    let mut out = Vec::new();
    for yo in 0..ho {
        for xo in 0..wo {
            for c in 0..x.c {
                let mut best = (f32::NEG_INFINITY, 0);
                for d in 0..s.k * s.k {
                    let v = x.data[x.idx(0, yo * s.stride + d / s.k, xo * s.stride + d % s.k, c)];
                    if v > best.0 {
                        best = (v, d as u32);
                    }
                }
                out.push(best.1);
            }
        }
    }
    out
}

/// ReLU signs and pool argmaxes of the last forward pass: equal signatures at both ends of a
/// finite difference mean no kink lies between them.
fn signature(net: &UNet) -> Vec<u32> {
    let st = &net.states[0];
    let mut sig = Vec::new();
    for layer in &net.layers {
        match *layer {
            Layer::Conv { out, .. } | Layer::Up { out, .. } => {
                sig.extend(st.acts[out].iter().map(|&v| u32::from(v > 0.0)))
            }
            Layer::Pool { spec, input, .. } => {
                let (h, w, c) = net.dims[input];
                let x = Nhwc { n: 1, h, w, c, data: st.acts[input].clone() };
                sig.extend(pool_argmax(&x, spec));
            }
        }
    }
    sig
}

#[test]
fn unet_gradients_match_finite_differences() {
    let cfg = UNetConfig { base_channels: 2, ..UNetConfig::tiny() };
    let mut net = UNet::new(cfg, 21).expect("net");
    perturb_biases(&mut net, 22);
    let x = occupancy(1, cfg.input_size_px, 23);
    let logits = net.try_forward_train(&x).expect("forward").clone();
    let r = rand_vec(logits.len(), 24);
    net.zero_grad();
    net.try_backward(&Nhwc { data: r.clone(), ..logits }).expect("backward");
    let grads: Vec<Vec<f32>> = net.params().iter().map(|p| p.grad.clone()).collect();
    let mut checked = 0;
    for pi in 0..net.params().len() {
        let mut here = 0;
        for i in probe_indices(net.params()[pi].len(), 16) {
            if here == 2 {
                break;
            }
            let mut v = net.params()[pi].value.clone();
            let (fd, ok) = central_diff(&mut v, i, 3e-3, |vals| {
                net.params_mut()[pi].value.copy_from_slice(vals);
                let out = net.try_forward(&x).expect("forward");
                (project(&out.data, &r), signature(&net))
            });
            net.params_mut()[pi].value = v;
            if ok {
                assert_grad(&net.params()[pi].name, i, fd, grads[pi][i], 3e-3, 3e-3);
                here += 1;
            }
        }
        checked += here;
    }
    assert!(checked >= 20, "only {checked} probes away from kinks");
}

fn sgd_steps(threads: usize, batch: usize) -> Vec<Param> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
    pool.install(|| {
        let cfg = UNetConfig::tiny();
        let mut net = UNet::new(cfg, 31).expect("net");
        for step in 0..3 {
            let x = occupancy(batch, cfg.input_size_px, 40 + step);
            let logits = net.forward_train(&x).clone();
            // Gradient of a per-pixel BCE against the input itself: sigmoid(z) - x.
            let g: Vec<f32> = logits
                .data
                .iter()
                .zip(&x.data)
                .map(|(&z, &t)| (crate::nn::sigmoid_scalar(z) - t) / logits.len() as f32)
                .collect();
            net.zero_grad();
            net.backward(&Nhwc { data: g, ..logits });
            for p in net.params_mut() {
                for (v, g) in p.value.iter_mut().zip(&p.grad) {
                    *v -= 0.5 * g;
                }
            }
        }
        net.params().to_vec()
    })
}

#[test]
fn training_is_bit_identical_on_one_and_two_threads() {
    let one = sgd_steps(1, 4);
    let two = sgd_steps(2, 4);
    let init = UNet::new(UNetConfig::tiny(), 31).expect("net");
    assert_ne!(one[0].value, init.params()[0].value, "training changed nothing");
    for (a, b) in one.iter().zip(&two) {
        assert!(
            a.value.iter().zip(&b.value).all(|(x, y)| x.to_bits() == y.to_bits()),
            "{} differs",
            a.name
        );
    }
    // Batch 1 runs layers row-parallel instead of images in parallel: also identical.
    let one_b1 = sgd_steps(1, 1);
    let two_b1 = sgd_steps(2, 1);
    for (a, b) in one_b1.iter().zip(&two_b1) {
        assert!(
            a.value.iter().zip(&b.value).all(|(x, y)| x.to_bits() == y.to_bits()),
            "{} differs",
            a.name
        );
    }
}

#[test]
fn scalar_and_simd_kernels_agree() {
    let cfg = UNetConfig::tiny();
    let mut fast = UNet::new(cfg, 51).expect("net");
    perturb_biases(&mut fast, 52);
    let mut slow = fast.clone();
    slow.isa = crate::nn::simd::Isa::Scalar;
    let x = occupancy(2, cfg.input_size_px, 53);
    let a = fast.try_forward_train(&x).expect("fwd").clone();
    let b = slow.try_forward_train(&x).expect("fwd").clone();
    assert_close("logits", &a.data, &b.data, 1e-5);
    let g = Nhwc { data: rand_vec(a.len(), 54), ..a };
    fast.try_backward(&g).expect("bwd");
    slow.try_backward(&g).expect("bwd");
    for (p, q) in fast.params().iter().zip(slow.params()) {
        assert_close(&p.name, &p.grad, &q.grad, 1e-4);
    }
}

#[test]
fn sparse_first_layers_are_bit_identical_to_dense() {
    let cfg = UNetConfig::tiny();
    let mut sparse = UNet::new(cfg, 61).expect("net");
    perturb_biases(&mut sparse, 62);
    let mut dense = sparse.clone();
    dense.set_sparse_input(false);
    let mut x = occupancy(2, cfg.input_size_px, 63);
    // Scale as PeTra's inference does (background 0, hits 255) and put hits on the border.
    x.data.iter_mut().for_each(|v| *v *= 255.0);
    for i in [0, 63, 64 * 63, 64 * 64 - 1, 64 * 30] {
        x.data[i] = 255.0;
    }
    let a = sparse.try_forward(&x).expect("fwd");
    let b = dense.try_forward(&x).expect("fwd");
    let s = &sparse.states[0];
    assert!(
        s.acts[1].iter().zip(&dense.states[0].acts[1]).all(|(p, q)| p.to_bits() == q.to_bits())
    );
    assert!(
        s.acts[2].iter().zip(&dense.states[0].acts[2]).all(|(p, q)| p.to_bits() == q.to_bits())
    );
    assert!(a.data.iter().zip(&b.data).all(|(p, q)| p.to_bits() == q.to_bits()));
    // An all-background image and a dense noise image (which falls back to the dense path).
    for x in [Nhwc::zeros(1, 64, 64, 1), rand_nhwc(1, 64, 64, 1, 64)] {
        let a = sparse.try_forward(&x).expect("fwd");
        let b = dense.try_forward(&x).expect("fwd");
        assert!(a.data.iter().zip(&b.data).all(|(p, q)| p.to_bits() == q.to_bits()));
    }
}
