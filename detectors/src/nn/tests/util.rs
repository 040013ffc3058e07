//! Helpers shared by the nn tests.

use candle_core::{Device, Tensor};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use crate::nn::Nhwc;

/// Uniform values in `-1..1` from a seeded generator.
pub fn rand_vec(len: usize, seed: u64) -> Vec<f32> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..len).map(|_| rng.random_range(-1.0f32..1.0)).collect()
}

/// Whether `a` and `b` hold the same floats bit for bit (same length).
pub fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits())
}

/// A random NHWC batch.
pub fn rand_nhwc(n: usize, h: usize, w: usize, c: usize, seed: u64) -> Nhwc {
    Nhwc::from_vec(n, h, w, c, rand_vec(n * h * w * c, seed))
}

/// NHWC buffer to a candle NCHW tensor.
pub fn to_candle(t: &Nhwc) -> Tensor {
    Tensor::from_vec(t.data.clone(), (t.n, t.h, t.w, t.c), &Device::Cpu)
        .and_then(|x| x.permute((0, 3, 1, 2)))
        .and_then(|x| x.contiguous())
        .expect("tensor")
}

/// Candle NCHW tensor back to NHWC.
pub fn from_candle(t: &Tensor) -> Nhwc {
    let (n, c, h, w) = t.dims4().expect("4-d");
    let data = t
        .permute((0, 2, 3, 1))
        .and_then(|x| x.contiguous())
        .and_then(|x| x.flatten_all())
        .and_then(|x| x.to_vec1::<f32>())
        .expect("data");
    Nhwc::from_vec(n, h, w, c, data)
}

/// Keras kernel `[kh, kw, in, out]` to candle's `[out, in, kh, kw]`.
pub fn kernel_to_candle(k: &[f32], kh: usize, kw: usize, cin: usize, cout: usize) -> Tensor {
    Tensor::from_vec(k.to_vec(), (kh, kw, cin, cout), &Device::Cpu)
        .and_then(|x| x.permute((3, 2, 0, 1)))
        .and_then(|x| x.contiguous())
        .expect("kernel")
}

/// Largest absolute difference, asserting equal lengths.
pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "length");
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// Asserts `|a - b| <= tol * max(1, |b|)` elementwise.
pub fn assert_close(what: &str, a: &[f32], b: &[f32], tol: f32) {
    assert_eq!(a.len(), b.len(), "{what}: length");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= tol * y.abs().max(1.0), "{what}[{i}]: {x} vs {y}");
    }
}

/// `sum(r * out)` in f64: the scalar whose gradient with respect to `out` is `r`.
pub fn project(out: &[f32], r: &[f32]) -> f64 {
    out.iter().zip(r).map(|(&o, &w)| o as f64 * w as f64).sum()
}

/// Central finite difference of `loss` with respect to `x[i]`, plus whether `pattern` (a
/// piecewise-linearity signature: ReLU signs, argmaxes) agreed at both ends, i.e. no kink was
/// crossed.
pub fn central_diff(
    x: &mut [f32],
    i: usize,
    eps: f32,
    mut loss: impl FnMut(&[f32]) -> (f64, Vec<u32>),
) -> (f64, bool) {
    let orig = x[i];
    x[i] = orig + eps;
    let (lp, pp) = loss(x);
    x[i] = orig - eps;
    let (lm, pm) = loss(x);
    x[i] = orig;
    ((lp - lm) / (2.0 * eps as f64), pp == pm)
}

/// Indices to probe: all of them when few, else an evenly spread sample of about `max`.
pub fn probe_indices(len: usize, max: usize) -> Vec<usize> {
    if len <= max {
        (0..len).collect()
    } else {
        (0..max).map(|k| k * len / max + (k * 7919) % (len / max).max(1)).collect()
    }
}

/// Asserts a finite-difference gradient matches: `|fd - g| <= atol + rtol |g|`.
pub fn assert_grad(what: &str, i: usize, fd: f64, g: f32, atol: f64, rtol: f64) {
    let g = g as f64;
    assert!(
        (fd - g).abs() <= atol + rtol * g.abs(),
        "{what}[{i}]: finite difference {fd} vs analytic {g}"
    );
}
