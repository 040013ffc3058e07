//! Shape and pointwise layers: nearest upsampling ×k, channel concatenation, ReLU, sigmoid, each
//! with its backward pass. (The U-Net fuses upsampling and concatenation into its decoder
//! convolutions, see [`crate::nn::upconv`]; these are the plain forms, used by tests and
//! other networks.)

use super::error::{NnError, Result};
use super::tensor::Nhwc;

/// Nearest-neighbour upsampling by an integer factor `k`: `out[y][x] = in[y / k][x / k]`.
pub fn upsample_nearest(input: &Nhwc, k: usize) -> Result<Nhwc> {
    if k == 0 {
        return Err(NnError::InvalidConfig("upsampling factor 0".into()));
    }
    let (h, w, c) = (input.h * k, input.w * k, input.c);
    let mut out = Nhwc::zeros(input.n, h, w, c);
    for n in 0..input.n {
        for y in 0..h {
            for x in 0..w {
                let src = input.idx(n, y / k, x / k, 0);
                let dst = out.idx(n, y, x, 0);
                out.data[dst..dst + c].copy_from_slice(&input.data[src..src + c]);
            }
        }
    }
    Ok(out)
}

/// Gradient of [`upsample_nearest`]: each input pixel receives the sum of its `k × k` block.
pub fn upsample_nearest_backward(grad_out: &Nhwc, k: usize) -> Result<Nhwc> {
    if k == 0 || !grad_out.h.is_multiple_of(k) || !grad_out.w.is_multiple_of(k) {
        return Err(NnError::InvalidConfig(format!(
            "upsampling gradient {}x{} not divisible by factor {k}",
            grad_out.h, grad_out.w
        )));
    }
    let mut gin = Nhwc::zeros(grad_out.n, grad_out.h / k, grad_out.w / k, grad_out.c);
    for n in 0..grad_out.n {
        for y in 0..grad_out.h {
            for x in 0..grad_out.w {
                let src = grad_out.idx(n, y, x, 0);
                let dst = gin.idx(n, y / k, x / k, 0);
                for ch in 0..grad_out.c {
                    gin.data[dst + ch] += grad_out.data[src + ch];
                }
            }
        }
    }
    Ok(gin)
}

/// Concatenates `a` and `b` along channels (`a`'s channels first).
pub fn concat_channels(a: &Nhwc, b: &Nhwc) -> Result<Nhwc> {
    if (a.n, a.h, a.w) != (b.n, b.h, b.w) {
        return Err(NnError::Shape {
            what: "concat second input".into(),
            expected: vec![a.n, a.h, a.w, b.c],
            got: vec![b.n, b.h, b.w, b.c],
        });
    }
    let mut out = Nhwc::zeros(a.n, a.h, a.w, a.c + b.c);
    for ((dst, pa), pb) in out
        .data
        .chunks_exact_mut(a.c + b.c)
        .zip(a.data.chunks_exact(a.c.max(1)))
        .zip(b.data.chunks_exact(b.c.max(1)))
    {
        dst[..a.c].copy_from_slice(&pa[..a.c]);
        dst[a.c..].copy_from_slice(&pb[..b.c]);
    }
    Ok(out)
}

/// Gradient of [`concat_channels`]: splits `grad` into its first `ca` channels and the rest.
pub fn concat_channels_backward(grad: &Nhwc, ca: usize) -> Result<(Nhwc, Nhwc)> {
    if ca > grad.c {
        return Err(NnError::InvalidConfig(format!("split at channel {ca} of {}", grad.c)));
    }
    let cb = grad.c - ca;
    let mut ga = Nhwc::zeros(grad.n, grad.h, grad.w, ca);
    let mut gb = Nhwc::zeros(grad.n, grad.h, grad.w, cb);
    for (i, src) in grad.data.chunks_exact(grad.c.max(1)).enumerate() {
        ga.data[i * ca..][..ca].copy_from_slice(&src[..ca]);
        gb.data[i * cb..][..cb].copy_from_slice(&src[ca..]);
    }
    Ok((ga, gb))
}

/// `max(x, 0)`, elementwise.
pub fn relu(input: &Nhwc) -> Nhwc {
    let mut out = input.clone();
    out.data.iter_mut().for_each(|v| *v = v.max(0.0));
    out
}

/// Gradient of [`relu`] given its output: passes where the output is positive.
pub fn relu_backward(output: &Nhwc, grad_out: &Nhwc) -> Nhwc {
    let mut g = grad_out.clone();
    for (gv, &o) in g.data.iter_mut().zip(&output.data) {
        if o <= 0.0 {
            *gv = 0.0;
        }
    }
    g
}

/// The logistic function, computed without overflow for any finite input.
#[inline]
pub fn sigmoid_scalar(x: f32) -> f32 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

/// `1 / (1 + exp(-x))`, elementwise.
pub fn sigmoid(input: &Nhwc) -> Nhwc {
    let mut out = input.clone();
    out.data.iter_mut().for_each(|v| *v = sigmoid_scalar(*v));
    out
}

/// Gradient of [`sigmoid`] given its output `s`: `grad * s * (1 - s)`.
pub fn sigmoid_backward(output: &Nhwc, grad_out: &Nhwc) -> Nhwc {
    let mut g = grad_out.clone();
    for (gv, &s) in g.data.iter_mut().zip(&output.data) {
        *gv *= s * (1.0 - s);
    }
    g
}
