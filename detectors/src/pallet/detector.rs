//! The patch network (thesis Table 5.3) over region proposals, and the box classifier
//! (Table 5.4), as [`Sequential`] networks.

use super::boxes::{PxBox, ScoredBox, nms};
use super::image::{ImageConfig, ScanImage};
use super::proposals::{ProposalConfig, propose};
use crate::nn::{LayerSpec, Nhwc, Sequential, SequentialConfig};
use scanbench_types::LaserScan;
use serde::{Deserialize, Serialize};

/// The patch network: `patch × patch × 3` → 2 × (conv 3×3×`filters`, pad 1, ReLU) → max-pool
/// 3 stride 1 → FC `hidden` → ReLU → FC 2 (softmax in the loss). The thesis: 32, 40, 64.
pub fn patch_net_config(patch: usize, filters: usize, hidden: usize) -> SequentialConfig {
    SequentialConfig {
        input: [patch, patch, 3],
        layers: vec![
            LayerSpec::Conv { k: 3, units: filters, pad: true, relu: true },
            LayerSpec::Conv { k: 3, units: filters, pad: true, relu: true },
            LayerSpec::MaxPool { k: 3, stride: 1 },
            LayerSpec::Dense { units: hidden, relu: true },
            LayerSpec::Dense { units: 2, relu: false },
        ],
    }
}

/// The classifier: `canvas × canvas × 3` → conv `k×k×filters` (valid) → ReLU → max-pool
/// `pool` stride 2 → FC 2. The thesis: 250, 20, 25, 5.
pub fn classifier_config(canvas: usize, k: usize, filters: usize, pool: usize) -> SequentialConfig {
    SequentialConfig {
        input: [canvas, canvas, 3],
        layers: vec![
            LayerSpec::Conv { k, units: filters, pad: false, relu: true },
            LayerSpec::MaxPool { k: pool, stride: 2 },
            LayerSpec::Dense { units: 2, relu: false },
        ],
    }
}

/// `softmax(logits)[1]` of each `[n, 1, 1, 2]` row: the pallet probability.
pub fn softmax_p1(logits: &Nhwc) -> Vec<f64> {
    logits
        .data
        .chunks_exact(2)
        .map(|l| {
            let (a, b) = (f64::from(l[0]), f64::from(l[1]));
            1.0 / (1.0 + (a - b).exp())
        })
        .collect()
}

/// The patches of `boxes` in `image` as one batch `[n, patch, patch, 3]`.
pub fn crop_batch(image: &ScanImage, boxes: &[PxBox], patch: usize) -> Nhwc {
    let mut out = Nhwc::zeros(boxes.len(), patch, patch, 3);
    let len = patch * patch * 3;
    for (b, dst) in boxes.iter().zip(out.data.chunks_exact_mut(len)) {
        image.crop_into(b, patch, 3, dst);
    }
    out
}

/// Detector settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorConfig {
    /// Image geometry.
    pub image: ImageConfig,
    /// Proposals.
    pub proposals: ProposalConfig,
    /// Patch side, pixels.
    pub patch: usize,
    /// Proposals scoring below this are dropped before NMS.
    pub score_threshold: f64,
    /// NMS overlap (thesis: 0.3).
    pub nms_overlap: f64,
}

/// Proposals → patch network → threshold → NMS.
#[derive(Debug, Clone)]
pub struct PalletDetector {
    /// The trained patch network.
    pub net: Sequential,
    /// Settings.
    pub config: DetectorConfig,
}

impl PalletDetector {
    /// Detections in one scan (image pixels), best first.
    pub fn detect(&self, scan: &LaserScan) -> Vec<ScoredBox> {
        let image = ScanImage::from_scan(scan, &self.config.image);
        self.detect_image(scan, &image)
    }

    /// Detections with the scan's image already drawn.
    pub fn detect_image(&self, scan: &LaserScan, image: &ScanImage) -> Vec<ScoredBox> {
        let boxes = propose(scan, &self.config.image, &self.config.proposals);
        if boxes.is_empty() {
            return Vec::new();
        }
        let batch = crop_batch(image, &boxes, self.config.patch);
        let Ok(logits) = self.net.try_forward(&batch) else { return Vec::new() };
        let scored: Vec<ScoredBox> = boxes
            .iter()
            .zip(softmax_p1(&logits))
            .filter(|(_, s)| *s >= self.config.score_threshold)
            .map(|(&bbox, score)| ScoredBox { bbox, score })
            .collect();
        nms(&scored, self.config.nms_overlap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::Trainable;

    #[test]
    fn thesis_networks_have_the_tables_shapes() {
        let patch = Sequential::new(patch_net_config(32, 40, 64), 0).unwrap();
        // conv 3·3·3·40+40, conv 3·3·40·40+40, FC 30·30·40·64+64, FC 64·2+2.
        let expected = (1080 + 40) + (14_400 + 40) + (2_304_000 + 64) + (128 + 2);
        assert_eq!(patch.num_params(), expected);
        let clf = Sequential::new(classifier_config(250, 20, 25, 5), 0).unwrap();
        // conv 20·20·3·25+25; 231 → pool 5/2 → 114; FC 114·114·25·2+2.
        assert_eq!(clf.num_params(), 30_025 + 649_802);
        let p = softmax_p1(&Nhwc::from_vec(2, 1, 1, 2, vec![0.0, 0.0, -1.0, 1.0]));
        assert!((p[0] - 0.5).abs() < 1e-12 && (p[1] - 1.0 / (1.0 + (-2f64).exp())).abs() < 1e-12);
    }
}
