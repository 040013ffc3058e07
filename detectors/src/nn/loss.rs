//! Losses on logits: each returns the loss value and writes the gradient with respect to the
//! logits into a reused buffer.
//!
//! All sums run in `f64` over fixed chunks (in parallel) whose partial sums are added in chunk
//! order, so a loss and its gradient are bit-identical whatever the thread count. Every loss is a mean (over the batch, or over pixels), so its gradient
//! already carries the `1 / count` factor the optimiser expects.
//!
//! ```
//! use scanbench_detectors::nn::{Loss, Nhwc};
//! let logits = Nhwc::zeros(1, 2, 2, 1); // sigmoid = 1/2 everywhere
//! let target = Nhwc::from_vec(1, 2, 2, 1, vec![1.0, 0.0, 0.0, 0.0]);
//! let mut grad = Nhwc::default();
//! let loss = Loss::petra().compute(&logits, &target, &mut grad).unwrap();
//! // intersection 1/2, sums 1 and 2: -(2 * 1/2 + 1) / (1 + 2 + 1)
//! assert!((loss + 1.0 / 2.0).abs() < 1e-12);
//! ```

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::Nhwc;
use super::train_error::{Result, TrainError, check_shape};

/// How the soft Dice is reduced over a batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DiceReduction {
    /// One Dice over the whole batch tensor, as Keras' `K.flatten` computes it (PeTra's loss).
    #[default]
    Batch,
    /// The mean over images of each image's Dice.
    PerImage,
}

/// A training loss on the network's logits (pre-activation outputs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Loss {
    /// Negative soft Dice on `sigmoid(logits)`:
    /// `-(2 Σ t p + smooth) / (Σ t + Σ p + smooth)`. Targets in `[0, 1]`.
    Dice {
        /// Added to numerator and denominator (PeTra: 1).
        smooth: f64,
        /// Whole batch (PeTra) or per image.
        reduction: DiceReduction,
    },
    /// Binary cross-entropy on `sigmoid(logits)`, mean over every element, computed stably as
    /// `max(x, 0) - x y + ln(1 + e^(-|x|))`. Targets in `[0, 1]`.
    BceWithLogits,
    /// Softmax over the channel axis, cross-entropy with a target distribution (e.g. one-hot)
    /// per pixel, mean over pixels; log-sum-exp with the maximum subtracted.
    SoftmaxCrossEntropy,
    /// Negative soft Dice plus `bce_weight` × mean binary cross-entropy (the usual "Dice + BCE"
    /// of segmentation with rare foreground). With 0.05 % leg pixels the Dice gradient vanishes
    /// through the sigmoid while the output is near zero everywhere, and a 256² U-Net can sit
    /// on that all-zero plateau for epochs; the cross-entropy's gradient does not saturate
    /// there and moves it off.
    DiceBce {
        /// Dice smoothing (PeTra: 1).
        smooth: f64,
        /// Dice over the whole batch or per image.
        reduction: DiceReduction,
        /// Weight of the cross-entropy term (≥ 0).
        bce_weight: f64,
    },
}

impl Default for Loss {
    fn default() -> Self {
        Self::petra()
    }
}

impl Loss {
    /// PeTra's loss: negative Dice with smoothing 1 over the whole batch.
    pub fn petra() -> Self {
        Self::Dice { smooth: 1.0, reduction: DiceReduction::Batch }
    }

    /// The loss of `logits` against `target` (same shape); the gradient with respect to the
    /// logits goes into `grad`, which is resized to the logits' shape (no allocation once it has
    /// grown).
    pub fn compute(&self, logits: &Nhwc, target: &Nhwc, grad: &mut Nhwc) -> Result<f64> {
        match *self {
            Self::Dice { smooth, reduction } => dice_loss(logits, target, smooth, reduction, grad),
            Self::BceWithLogits => bce_with_logits(logits, target, grad),
            Self::SoftmaxCrossEntropy => softmax_cross_entropy(logits, target, grad),
            Self::DiceBce { smooth, reduction, bce_weight } => {
                if !(bce_weight.is_finite() && bce_weight >= 0.0) {
                    return Err(TrainError::InvalidConfig {
                        field: "loss.bce_weight",
                        reason: format!("must be finite and >= 0, got {bce_weight}"),
                    });
                }
                let dice = dice_loss(logits, target, smooth, reduction, grad)?;
                Ok(dice + bce_weight * bce_pass(logits, target, bce_weight, grad, true)?)
            }
        }
    }
}

/// `[n, h, w, c]` of a buffer.
pub(crate) fn shape_of(t: &Nhwc) -> [usize; 4] {
    [t.n, t.h, t.w, t.c]
}

/// Checks that logits and target agree and are consistent, and sizes `grad` like the logits.
fn prepare(logits: &Nhwc, target: &Nhwc, grad: &mut Nhwc) -> Result<()> {
    let shape = shape_of(logits);
    check_shape("loss: logits buffer vs its shape", &[shape.iter().product()], &[logits.len()])?;
    check_shape("loss: target vs logits", &shape, &shape_of(target))?;
    check_shape("loss: target buffer vs its shape", &[logits.len()], &[target.len()])?;
    if logits.is_empty() {
        return Err(TrainError::EmptyDataset { what: "loss over an empty batch".into() });
    }
    grad.resize(logits.n, logits.h, logits.w, logits.c);
    Ok(())
}

fn finite(value: f64, what: &str) -> Result<f64> {
    if value.is_finite() { Ok(value) } else { Err(TrainError::NonFinite { what: what.into() }) }
}

/// Elements per chunk of the parallel loss loops. Partial sums are taken per fixed chunk and
/// added in chunk order, so a loss does not depend on the thread count.
const CHUNK: usize = 1 << 13;

/// `e = exp(-|x|)`, the one transcendental of the logistic function: from it,
/// `sigmoid(x) = 1 / (1 + e)` for `x >= 0`, `e / (1 + e)` otherwise, and
/// `sigmoid'(x) = e / (1 + e)²`, all stable for any finite `x`.
#[inline]
fn exp_neg_abs(x: f64) -> f64 {
    (-x.abs()).exp()
}

#[inline]
fn sigmoid_from(x: f64, e: f64) -> f64 {
    if x >= 0.0 { 1.0 / (1.0 + e) } else { e / (1.0 + e) }
}

/// Sums arrays of partial sums in order.
fn sum_in_order<const K: usize>(partials: &[[f64; K]]) -> [f64; K] {
    partials.iter().fold([0.0; K], |acc, p| std::array::from_fn(|k| acc[k] + p[k]))
}

/// Negative soft Dice on `sigmoid(logits)` with smoothing `smooth`; see [`Loss::Dice`].
pub fn dice_loss(
    logits: &Nhwc,
    target: &Nhwc,
    smooth: f64,
    reduction: DiceReduction,
    grad: &mut Nhwc,
) -> Result<f64> {
    prepare(logits, target, grad)?;
    if !(smooth.is_finite() && smooth > 0.0) {
        return Err(TrainError::InvalidConfig {
            field: "loss.smooth",
            reason: format!("must be finite and > 0, got {smooth}"),
        });
    }
    let (groups, group_weight) = match reduction {
        DiceReduction::Batch => (1, 1.0),
        DiceReduction::PerImage => (logits.n, 1.0 / logits.n as f64),
    };
    let group_len = logits.len() / groups;
    let mut loss = 0.0;
    for g in 0..groups {
        let range = g * group_len..(g + 1) * group_len;
        let (x, t) = (&logits.data[range.clone()], &target.data[range.clone()]);
        let grad = &mut grad.data[range];
        // Pass 1: the three sums; `grad` keeps e = exp(-|x|) for pass 2.
        let partials: Vec<[f64; 3]> = grad
            .par_chunks_mut(CHUNK)
            .zip(x.par_chunks(CHUNK).zip(t.par_chunks(CHUNK)))
            .map(|(g, (x, t))| {
                let mut sums = [0.0f64; 3];
                for ((gi, &xi), &ti) in g.iter_mut().zip(x).zip(t) {
                    let (xi, ti) = (f64::from(xi), f64::from(ti));
                    let e = exp_neg_abs(xi);
                    let p = sigmoid_from(xi, e);
                    *gi = e as f32;
                    sums[0] += ti * p;
                    sums[1] += ti;
                    sums[2] += p;
                }
                sums
            })
            .collect();
        let [inter, sum_t, sum_p] = sum_in_order(&partials);
        let num = 2.0 * inter + smooth;
        let den = sum_t + sum_p + smooth;
        let dice = finite(num / den, "Dice loss")?;
        loss -= group_weight * dice;
        // d(-dice)/dp_i = -(2 t_i den - num) / den², times dp/dx = e / (1 + e)².
        let scale = group_weight / (den * den);
        grad.par_chunks_mut(CHUNK).zip(t.par_chunks(CHUNK)).for_each(|(g, t)| {
            for (gi, &ti) in g.iter_mut().zip(t) {
                let e = f64::from(*gi);
                let dp_dx = e / ((1.0 + e) * (1.0 + e));
                *gi = (-(2.0 * f64::from(ti) * den - num) * scale * dp_dx) as f32;
            }
        });
    }
    Ok(loss)
}

/// Binary cross-entropy with logits, mean over all elements; see [`Loss::BceWithLogits`].
/// Finite for any finite logit (e.g. `|x| = 1e4`).
pub fn bce_with_logits(logits: &Nhwc, target: &Nhwc, grad: &mut Nhwc) -> Result<f64> {
    prepare(logits, target, grad)?;
    bce_pass(logits, target, 1.0, grad, false)
}

/// Mean binary cross-entropy of `logits` (checked by the caller); its gradient times
/// `weight` is written into `grad`, or added to what `grad` holds when `add`.
fn bce_pass(logits: &Nhwc, target: &Nhwc, weight: f64, grad: &mut Nhwc, add: bool) -> Result<f64> {
    let inv_count = 1.0 / logits.len() as f64;
    let grad_scale = weight * inv_count;
    let partials: Vec<[f64; 1]> = grad
        .data
        .par_chunks_mut(CHUNK)
        .zip(logits.data.par_chunks(CHUNK).zip(target.data.par_chunks(CHUNK)))
        .map(|(g, (x, y))| {
            let mut sum = 0.0f64;
            for ((gi, &xi), &yi) in g.iter_mut().zip(x).zip(y) {
                let (xi, yi) = (f64::from(xi), f64::from(yi));
                let e = exp_neg_abs(xi);
                sum += xi.max(0.0) - xi * yi + e.ln_1p();
                let g = ((sigmoid_from(xi, e) - yi) * grad_scale) as f32;
                *gi = if add { *gi + g } else { g };
            }
            [sum]
        })
        .collect();
    finite(sum_in_order(&partials)[0] * inv_count, "binary cross-entropy loss")
}

/// Softmax cross-entropy over the channel axis, mean over pixels; see
/// [`Loss::SoftmaxCrossEntropy`]. The target holds one distribution per pixel (its channel
/// values need not sum to one: the gradient is `Σ_c t_c · softmax - t`).
pub fn softmax_cross_entropy(logits: &Nhwc, target: &Nhwc, grad: &mut Nhwc) -> Result<f64> {
    prepare(logits, target, grad)?;
    let c = logits.c;
    let inv_pixels = 1.0 / (logits.len() / c) as f64;
    let chunk = (CHUNK / c).max(1) * c;
    let partials: Vec<[f64; 1]> = grad
        .data
        .par_chunks_mut(chunk)
        .zip(logits.data.par_chunks(chunk).zip(target.data.par_chunks(chunk)))
        .map(|(g, (x, t))| {
            let mut sum = 0.0f64;
            let pixels = x.chunks_exact(c).zip(t.chunks_exact(c)).zip(g.chunks_exact_mut(c));
            for ((x, t), g) in pixels {
                let max = x.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(f64::from(v)));
                let sum_exp: f64 = x.iter().map(|&v| (f64::from(v) - max).exp()).sum();
                let lse = max + sum_exp.ln();
                let mass: f64 = t.iter().map(|&v| f64::from(v)).sum();
                for ((&xi, &ti), gi) in x.iter().zip(t).zip(g.iter_mut()) {
                    let log_p = f64::from(xi) - lse;
                    sum -= f64::from(ti) * log_p;
                    *gi = ((mass * log_p.exp() - f64::from(ti)) * inv_pixels) as f32;
                }
            }
            [sum]
        })
        .collect();
    finite(sum_in_order(&partials)[0] * inv_pixels, "softmax cross-entropy loss")
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng, rngs::StdRng};

    fn random(n: usize, h: usize, w: usize, c: usize, seed: u64, lo: f32, hi: f32) -> Nhwc {
        let mut rng = StdRng::seed_from_u64(seed);
        let data = (0..n * h * w * c).map(|_| rng.random_range(lo..hi)).collect();
        Nhwc::from_vec(n, h, w, c, data)
    }

    /// Central finite differences of `loss` at every logit, against its analytic gradient.
    fn check_gradient(loss: Loss, logits: &Nhwc, target: &Nhwc) {
        let mut grad = Nhwc::default();
        loss.compute(logits, target, &mut grad).unwrap();
        let mut scratch = Nhwc::default();
        let h = 1.0f32 / 256.0;
        for i in 0..logits.len() {
            let mut plus = logits.clone();
            plus.data[i] += h;
            let mut minus = logits.clone();
            minus.data[i] -= h;
            let lp = loss.compute(&plus, target, &mut scratch).unwrap();
            let lm = loss.compute(&minus, target, &mut scratch).unwrap();
            let step = f64::from(plus.data[i]) - f64::from(minus.data[i]);
            let fd = (lp - lm) / step;
            let an = f64::from(grad.data[i]);
            assert!(
                (fd - an).abs() <= 1e-4 * (1.0 + fd.abs().max(an.abs())) + 1e-6,
                "{loss:?} element {i}: finite difference {fd} vs analytic {an}"
            );
        }
    }

    #[test]
    fn dice_hand_computed() {
        let logits = Nhwc::zeros(1, 2, 2, 1);
        let target = Nhwc::from_vec(1, 2, 2, 1, vec![1.0, 0.0, 0.0, 0.0]);
        let mut grad = Nhwc::default();
        let loss = Loss::petra().compute(&logits, &target, &mut grad).unwrap();
        assert!((loss - (-(2.0 * 0.5 + 1.0) / (1.0 + 2.0 + 1.0))).abs() < 1e-12);
        // d/dp_i = -(2 t_i 4 - 2) / 16, times p(1-p) = 1/4: t=1 -> -6/64, t=0 -> 2/64.
        assert!((f64::from(grad.data[0]) + 6.0 / 64.0).abs() < 1e-7);
        assert!((f64::from(grad.data[1]) - 2.0 / 64.0).abs() < 1e-7);
    }

    #[test]
    fn dice_per_image_is_the_mean_of_image_dice() {
        // Image 0: p = 1/2 on 2 pixels, t = [1, 1]: (2 * 1 + 1) / (2 + 1 + 1) = 3/4.
        // Image 1: p = 1/2 on 2 pixels, t = [0, 0]: (0 + 1) / (0 + 1 + 1) = 1/2.
        let logits = Nhwc::zeros(2, 1, 2, 1);
        let target = Nhwc::from_vec(2, 1, 2, 1, vec![1.0, 1.0, 0.0, 0.0]);
        let mut grad = Nhwc::default();
        let per_image = Loss::Dice { smooth: 1.0, reduction: DiceReduction::PerImage };
        let loss = per_image.compute(&logits, &target, &mut grad).unwrap();
        assert!((loss + (3.0 / 4.0 + 1.0 / 2.0) / 2.0).abs() < 1e-12);
        // Whole batch: (2 * 1 + 1) / (2 + 2 + 1) = 3/5.
        let loss = Loss::petra().compute(&logits, &target, &mut grad).unwrap();
        assert!((loss + 3.0 / 5.0).abs() < 1e-12);
    }

    #[test]
    fn bce_hand_computed() {
        // x = 0, y = 1: ln 2. x = ln 3 (p = 3/4), y = 0: -ln(1/4) = ln 4.
        let logits = Nhwc::from_vec(1, 1, 2, 1, vec![0.0, 3.0f32.ln()]);
        let target = Nhwc::from_vec(1, 1, 2, 1, vec![1.0, 0.0]);
        let mut grad = Nhwc::default();
        let loss = Loss::BceWithLogits.compute(&logits, &target, &mut grad).unwrap();
        let expected = (2.0f64.ln() + 4.0f64.ln()) / 2.0;
        assert!((loss - expected).abs() < 1e-7, "{loss} vs {expected}");
        assert!((f64::from(grad.data[0]) - (1.0 / 2.0 - 1.0) / 2.0).abs() < 1e-7);
        assert!((f64::from(grad.data[1]) - (3.0 / 4.0) / 2.0).abs() < 1e-7);
    }

    #[test]
    fn softmax_cross_entropy_hand_computed() {
        // Pixel 0: logits [0, ln 3] -> softmax [1/4, 3/4], class 1: -ln(3/4).
        // Pixel 1: logits [5, 5] -> [1/2, 1/2], class 0: ln 2.
        let logits = Nhwc::from_vec(1, 1, 2, 2, vec![0.0, 3.0f32.ln(), 5.0, 5.0]);
        let target = Nhwc::from_vec(1, 1, 2, 2, vec![0.0, 1.0, 1.0, 0.0]);
        let mut grad = Nhwc::default();
        let loss = Loss::SoftmaxCrossEntropy.compute(&logits, &target, &mut grad).unwrap();
        let expected = (-(3.0f64 / 4.0).ln() + 2.0f64.ln()) / 2.0;
        assert!((loss - expected).abs() < 1e-7);
        let expected_grad = [1.0 / 8.0, -1.0 / 8.0, -1.0 / 4.0, 1.0 / 4.0];
        for (g, e) in grad.data.iter().zip(expected_grad) {
            assert!((f64::from(*g) - e).abs() < 1e-7, "{g} vs {e}");
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let logits = random(2, 3, 3, 1, 1, -3.0, 3.0);
        let mut target = random(2, 3, 3, 1, 2, 0.0, 1.0);
        target.data.iter_mut().for_each(|t| *t = if *t > 0.6 { 1.0 } else { 0.0 });
        check_gradient(Loss::petra(), &logits, &target);
        let per_image = Loss::Dice { smooth: 1.0, reduction: DiceReduction::PerImage };
        check_gradient(per_image, &logits, &target);
        check_gradient(Loss::BceWithLogits, &logits, &random(2, 3, 3, 1, 3, 0.0, 1.0));
        let logits = random(2, 2, 3, 4, 4, -4.0, 4.0);
        check_gradient(Loss::SoftmaxCrossEntropy, &logits, &random(2, 2, 3, 4, 5, 0.0, 1.0));
    }

    #[test]
    fn dice_bce_is_the_weighted_sum_of_its_parts() {
        let logits = random(2, 3, 3, 1, 6, -3.0, 3.0);
        let mut target = random(2, 3, 3, 1, 7, 0.0, 1.0);
        target.data.iter_mut().for_each(|t| *t = if *t > 0.7 { 1.0 } else { 0.0 });
        let combined =
            Loss::DiceBce { smooth: 1.0, reduction: DiceReduction::Batch, bce_weight: 2.5 };
        check_gradient(combined, &logits, &target);
        let (mut g, mut g_dice, mut g_bce) = (Nhwc::default(), Nhwc::default(), Nhwc::default());
        let l = combined.compute(&logits, &target, &mut g).unwrap();
        let l_dice = Loss::petra().compute(&logits, &target, &mut g_dice).unwrap();
        let l_bce = Loss::BceWithLogits.compute(&logits, &target, &mut g_bce).unwrap();
        assert!((l - (l_dice + 2.5 * l_bce)).abs() < 1e-12, "{l} vs {l_dice} + 2.5 × {l_bce}");
        for ((a, d), b) in g.data.iter().zip(&g_dice.data).zip(&g_bce.data) {
            assert!((a - (d + 2.5 * b)).abs() < 1e-7);
        }
        let bad = Loss::DiceBce { smooth: 1.0, reduction: DiceReduction::Batch, bce_weight: -1.0 };
        let err = bad.compute(&logits, &target, &mut g).unwrap_err().to_string();
        assert!(err.contains("bce_weight"), "{err}");
    }

    #[test]
    fn saturated_logits_stay_finite() {
        let logits = Nhwc::from_vec(1, 1, 4, 1, vec![1e4, -1e4, 1e4, -1e4]);
        let target = Nhwc::from_vec(1, 1, 4, 1, vec![1.0, 0.0, 0.0, 1.0]);
        let mut grad = Nhwc::default();
        for loss in [Loss::petra(), Loss::BceWithLogits] {
            let value = loss.compute(&logits, &target, &mut grad).unwrap();
            assert!(value.is_finite(), "{loss:?}");
            assert!(grad.data.iter().all(|g| g.is_finite()), "{loss:?}: {:?}", grad.data);
        }
        // Two right (0 each), two wrong by 1e4 each: mean 1e4 / 2.
        let bce = Loss::BceWithLogits.compute(&logits, &target, &mut grad).unwrap();
        assert!((bce - 1e4 / 2.0).abs() < 1e-9);
        let wide = Nhwc::from_vec(1, 1, 1, 3, vec![1e4, -1e4, 0.0]);
        let one_hot = Nhwc::from_vec(1, 1, 1, 3, vec![0.0, 1.0, 0.0]);
        let ce = Loss::SoftmaxCrossEntropy.compute(&wide, &one_hot, &mut grad).unwrap();
        assert!((ce - 2e4).abs() < 1e-9 && grad.data.iter().all(|g| g.is_finite()));
    }

    #[test]
    fn bad_inputs_are_errors() {
        let mut grad = Nhwc::default();
        let a = Nhwc::zeros(1, 2, 2, 1);
        let b = Nhwc::zeros(1, 2, 1, 1);
        assert!(matches!(
            Loss::petra().compute(&a, &b, &mut grad),
            Err(TrainError::ShapeMismatch { .. })
        ));
        let empty = Nhwc::zeros(0, 2, 2, 1);
        assert!(Loss::BceWithLogits.compute(&empty, &empty, &mut grad).is_err());
        let nan = Nhwc::from_vec(1, 1, 1, 1, vec![f32::NAN]);
        let one = Nhwc::from_vec(1, 1, 1, 1, vec![1.0]);
        for loss in [Loss::petra(), Loss::BceWithLogits, Loss::SoftmaxCrossEntropy] {
            assert!(matches!(
                loss.compute(&nan, &one, &mut grad),
                Err(TrainError::NonFinite { .. })
            ));
        }
    }
}
