//! The patch network (thesis Table 5.3) over region proposals, and the box classifier
//! (Table 5.4), as [`Sequential`] networks.

use super::boxes::{PxBox, ScoredBox, nms};
use super::image::{ImageConfig, ScanImage};
use super::proposals::{ProposalConfig, propose};
use crate::nn::{LayerSpec, Nhwc, NnError, Sequential, SequentialConfig};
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

/// The classifier's input for one box: the scan image masked to the box and resampled to the
/// whole `canvas × canvas × 3` (the thesis pastes each detected box, alone, on a canvas of the
/// image's size), written to `dst`.
pub fn classifier_input(image: &ScanImage, b: &PxBox, canvas: usize, dst: &mut [f32]) {
    let full = PxBox::new(0.0, 0.0, image.size as f64, image.size as f64);
    image.crop_masked_into(b, &full, canvas, 3, dst);
}

/// The box classifier (thesis Table 5.4), the second stage: it keeps a detected box when it
/// calls it a pallet with at least `threshold` probability.
#[derive(Debug, Clone)]
pub struct PalletClassifier {
    /// The trained classifier network (`canvas × canvas × 3` → 2).
    pub net: Sequential,
    /// Canvas side, pixels.
    pub canvas: usize,
    /// Pallet probability a box needs to be kept.
    pub threshold: f64,
}

impl PalletClassifier {
    /// The pallet probability of each box of `image`.
    pub fn probabilities(&self, image: &ScanImage, boxes: &[PxBox]) -> Result<Vec<f64>, NnError> {
        let len = self.canvas * self.canvas * 3;
        let mut batch = Nhwc::zeros(boxes.len(), self.canvas, self.canvas, 3);
        for (b, dst) in boxes.iter().zip(batch.data.chunks_exact_mut(len)) {
            classifier_input(image, b, self.canvas, dst);
        }
        Ok(softmax_p1(&self.net.try_forward(&batch)?))
    }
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

/// Proposals → patch network → threshold → NMS → (optionally) the box classifier.
#[derive(Debug, Clone)]
pub struct PalletDetector {
    /// The trained patch network.
    pub net: Sequential,
    /// Settings.
    pub config: DetectorConfig,
    /// The second stage; `None`: every box NMS keeps is a detection.
    pub classifier: Option<PalletClassifier>,
}

impl PalletDetector {
    /// Detections in one scan (image pixels), best first.
    pub fn detect(&self, scan: &LaserScan) -> Vec<ScoredBox> {
        let image = ScanImage::from_scan(scan, &self.config.image);
        self.detect_image(scan, &image)
    }

    /// [`PalletDetector::detect`] for each of `scans`, in order. The frames are independent,
    /// so they are shared out among the current rayon pool's threads, a frame at a time (its
    /// layers split the frame's batch further only when a thread is idle). Use it where the
    /// frames are known ahead, as in a recorded path: a frame's layers are too small to keep
    /// two threads busy, and on two cores (a Zen 1 EPYC) a 40-frame path took 0.6 to 0.9 times
    /// as long as with the frames detected one after the other, each split across both cores
    /// (criterion group `pallets`, `path_40_frames_ahead` against `path_40_frames`). The
    /// result is the same as `scans.iter().map(|s| self.detect(s))`, whatever the thread count.
    pub fn detect_frames<S>(&self, scans: &[S]) -> Vec<Vec<ScoredBox>>
    where
        S: std::borrow::Borrow<LaserScan> + Sync,
    {
        use rayon::prelude::*;
        scans.par_iter().with_max_len(1).map(|s| self.detect(s.borrow())).collect()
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
        let kept = nms(&scored, self.config.nms_overlap);
        let Some(clf) = &self.classifier else { return kept };
        if kept.is_empty() {
            return kept;
        }
        let boxes: Vec<PxBox> = kept.iter().map(|d| d.bbox).collect();
        let Ok(probs) = clf.probabilities(image, &boxes) else { return Vec::new() };
        kept.into_iter().zip(probs).filter(|(_, p)| *p >= clf.threshold).map(|(d, _)| d).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::Trainable;

    /// A 761-beam S3000-like scan of three short wall pieces 2 m ahead: several proposals.
    fn wall_scan() -> LaserScan {
        let n = 761;
        let inc = (190f32).to_radians() / (n - 1) as f32;
        let ranges = (0..n)
            .map(|i| {
                let a = -95f32.to_radians() + inc * i as f32;
                let r = 2.0 / a.cos();
                let piece = [340..360, 375..390, 420..440].iter().any(|p| p.contains(&i));
                if piece { r } else { f32::INFINITY }
            })
            .collect();
        LaserScan {
            stamp_s: 0.0,
            frame_id: "laser".into(),
            angle_min: -95f32.to_radians(),
            angle_max: 95f32.to_radians(),
            angle_increment: inc,
            time_increment: 0.0,
            scan_time: 0.04,
            range_min: 0.1,
            range_max: 49.0,
            ranges,
            intensities: vec![],
        }
    }

    /// The thesis image with 16-pixel patches and no score threshold (every box scored).
    fn small_config() -> DetectorConfig {
        DetectorConfig {
            image: ImageConfig::thesis(),
            proposals: ProposalConfig::default(),
            patch: 16,
            score_threshold: 0.0,
            nms_overlap: 0.3,
        }
    }

    #[test]
    fn the_classifier_stage_keeps_the_boxes_it_calls_pallets() {
        let config = small_config();
        let net = Sequential::new(patch_net_config(16, 2, 4), 1).unwrap();
        let alone = PalletDetector { net, config, classifier: None };
        let scan = wall_scan();
        let boxes = alone.detect(&scan);
        assert!(!boxes.is_empty(), "the wall gives proposals");
        let clf = |threshold| PalletClassifier {
            net: Sequential::new(classifier_config(32, 5, 2, 5), 2).unwrap(),
            canvas: 32,
            threshold,
        };
        let image = ScanImage::from_scan(&scan, &config.image);
        let bxs: Vec<PxBox> = boxes.iter().map(|d| d.bbox).collect();
        let probs = clf(0.5).probabilities(&image, &bxs).unwrap();
        assert_eq!(probs.len(), boxes.len());
        assert!(probs.iter().all(|p| (0.0..=1.0).contains(p)));
        // The gate at each box's own probability: exactly the boxes at or above it remain.
        let mut sorted = probs.clone();
        sorted.sort_by(f64::total_cmp);
        let mid = sorted[sorted.len() / 2];
        let gated = PalletDetector { classifier: Some(clf(mid)), ..alone.clone() }.detect(&scan);
        let expect: Vec<ScoredBox> =
            boxes.iter().zip(&probs).filter(|(_, p)| **p >= mid).map(|(d, _)| *d).collect();
        assert_eq!(gated, expect);
        let none = PalletDetector { classifier: Some(clf(1.1)), ..alone.clone() }.detect(&scan);
        assert!(none.is_empty());
        let all = PalletDetector { classifier: Some(clf(0.0)), ..alone }.detect(&scan);
        assert_eq!(all, boxes);
    }

    #[test]
    fn detect_frames_matches_frame_by_frame_on_any_thread_count() {
        let config = small_config();
        let classifier = Some(PalletClassifier {
            net: Sequential::new(classifier_config(32, 5, 2, 5), 2).unwrap(),
            canvas: 32,
            threshold: 0.4,
        });
        let net = Sequential::new(patch_net_config(16, 4, 8), 1).unwrap();
        let det = PalletDetector { net, config, classifier };
        // Frames that differ: the wall moved along, one frame with no return at all.
        let scans: Vec<LaserScan> = (0..7)
            .map(|k| {
                let mut s = wall_scan();
                s.ranges.rotate_right(9 * k);
                s.ranges.iter_mut().for_each(|r| *r *= 1.0 + 0.07 * k as f32);
                if k == 4 {
                    s.ranges.iter_mut().for_each(|r| *r = f32::INFINITY);
                }
                s
            })
            .collect();
        let want: Vec<Vec<ScoredBox>> = scans.iter().map(|s| det.detect(s)).collect();
        assert!(want.iter().filter(|d| !d.is_empty()).count() >= 5, "most frames detect");
        assert!(want[4].is_empty());
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            assert_eq!(pool.install(|| det.detect_frames(&scans)), want, "{threads} threads");
        }
    }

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
