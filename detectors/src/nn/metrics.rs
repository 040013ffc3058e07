//! Segmentation metrics from integer pixel counts: pixel accuracy and hard Dice.
//!
//! Counts are summed over batches and the ratios recomputed from the sums (never averaged per
//! batch), so a metric does not depend on how a set is batched.

use serde::{Deserialize, Serialize};

use super::Nhwc;
use super::loss::shape_of;
use super::train_error::{Result, check_shape};

/// Pixel counts of a thresholded prediction against a target.
///
/// One channel: a pixel is predicted positive when `sigmoid(logit) > 0.5` (logit > 0) and is
/// truly positive when its target is `> 0.5`. Several channels: the predicted and true classes
/// are the per-pixel argmax (first maximum wins), and "positive" means any class but 0
/// (class 0 is the background).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct PixelCounts {
    /// Pixels whose predicted class equals the true class.
    pub correct: u64,
    /// Pixels counted.
    pub total: u64,
    /// Positive in both (and, with several channels, the same class).
    pub true_pos: u64,
    /// Predicted positive, truly another class.
    pub false_pos: u64,
    /// Truly positive, predicted another class.
    pub false_neg: u64,
}

impl PixelCounts {
    /// Adds the counts of one batch of logits against its target (same shape).
    pub fn accumulate(&mut self, logits: &Nhwc, target: &Nhwc) -> Result<()> {
        check_shape("metrics: target vs logits", &shape_of(logits), &shape_of(target))?;
        check_shape("metrics: buffers", &[logits.len()], &[target.len()])?;
        if logits.c == 0 {
            return Ok(());
        }
        let pixels = logits.data.chunks_exact(logits.c).zip(target.data.chunks_exact(target.c));
        for (x, t) in pixels {
            let (pred, truth) = if logits.c == 1 {
                (usize::from(x[0] > 0.0), usize::from(t[0] > 0.5))
            } else {
                (argmax(x), argmax(t))
            };
            self.total += 1;
            self.correct += u64::from(pred == truth);
            match (pred != 0, truth != 0) {
                (true, true) if pred == truth => self.true_pos += 1,
                (true, true) => {
                    self.false_pos += 1;
                    self.false_neg += 1;
                }
                (true, false) => self.false_pos += 1,
                (false, true) => self.false_neg += 1,
                (false, false) => {}
            }
        }
        Ok(())
    }

    /// Adds another set of counts.
    pub fn merge(&mut self, other: &Self) {
        self.correct += other.correct;
        self.total += other.total;
        self.true_pos += other.true_pos;
        self.false_pos += other.false_pos;
        self.false_neg += other.false_neg;
    }

    /// `correct / total`; `None` when nothing was counted.
    pub fn accuracy(&self) -> Option<f64> {
        (self.total > 0).then(|| self.correct as f64 / self.total as f64)
    }

    /// Hard Dice `2 TP / (2 TP + FP + FN)`; 1 when neither prediction nor target has a positive
    /// pixel (they agree perfectly); `None` when nothing was counted.
    pub fn dice(&self) -> Option<f64> {
        let den = 2 * self.true_pos + self.false_pos + self.false_neg;
        (self.total > 0)
            .then(|| if den == 0 { 1.0 } else { (2 * self.true_pos) as f64 / den as f64 })
    }
}

/// Index of the first maximum (NaN never wins).
fn argmax(v: &[f32]) -> usize {
    let mut best = 0;
    for (i, &x) in v.iter().enumerate().skip(1) {
        if x > v[best] || v[best].is_nan() {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binary_counts_and_ratios() {
        // logits > 0 predicted positive: [+, +, -, -, +]; truth [1, 0, 1, 0, 1].
        let logits = Nhwc::from_vec(1, 1, 5, 1, vec![2.0, 0.5, -1.0, -3.0, 0.1]);
        let target = Nhwc::from_vec(1, 1, 5, 1, vec![1.0, 0.0, 1.0, 0.0, 1.0]);
        let mut counts = PixelCounts::default();
        counts.accumulate(&logits, &target).unwrap();
        assert_eq!((counts.true_pos, counts.false_pos, counts.false_neg), (2, 1, 1));
        assert_eq!(counts.accuracy(), Some(3.0 / 5.0));
        assert_eq!(counts.dice(), Some(4.0 / 6.0));
    }

    #[test]
    fn multiclass_uses_argmax_and_background_zero() {
        // Pixels: pred 1 / true 1 (TP), pred 2 / true 1 (FP + FN), pred 0 / true 0, pred 0 / true 2.
        let logits = vec![0., 1., 0., 0., 0., 1., 1., 0., 0., 1., 0., 0.];
        let target = vec![0., 1., 0., 0., 1., 0., 1., 0., 0., 0., 0., 1.];
        let mut counts = PixelCounts::default();
        let (logits, target) =
            (Nhwc::from_vec(1, 2, 2, 3, logits), Nhwc::from_vec(1, 2, 2, 3, target));
        counts.accumulate(&logits, &target).unwrap();
        assert_eq!(counts.accuracy(), Some(2.0 / 4.0));
        assert_eq!((counts.true_pos, counts.false_pos, counts.false_neg), (1, 1, 2));
        assert_eq!(counts.dice(), Some(2.0 / 5.0));
    }

    #[test]
    fn empty_prediction_and_target_agree() {
        let mut counts = PixelCounts::default();
        assert_eq!(counts.dice(), None);
        counts
            .accumulate(&Nhwc::from_vec(1, 1, 2, 1, vec![-1.0; 2]), &Nhwc::zeros(1, 1, 2, 1))
            .unwrap();
        assert_eq!((counts.dice(), counts.accuracy()), (Some(1.0), Some(1.0)));
    }
}
