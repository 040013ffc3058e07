//! Criterion group `pallets`: the thesis pipeline on one simulated S3000 scan (761 beams) of
//! the EMARO lab with a Euro pallet 3 m ahead: drawing the 250² image, region proposals, and
//! the whole detection (proposals → patch network → NMS) with the `ci` preset's narrow network
//! and the thesis' Table 5.3 network (2.3 M parameters; seeded weights and non-zero biases:
//! see [`with_nonzero_biases`]), the classifier stage on one box at both presets' canvases, and whole
//! frames: a 40-frame `pallet_tracks` path through detector, classifier, tracker and pose (the
//! thesis: 11-12 s in MATLAB; target 0.2 s), frame after frame (`path_40_frames`) and with the
//! frames detected ahead, shared out among the cores (`path_40_frames_ahead`, as the experiment
//! runs a recorded path). Untrained weights decide arbitrarily, so the path
//! benches pass every box NMS keeps to the classifier (threshold 0) and every box it scores to
//! the tracker: the most work a frame can take.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use scanbench_detectors::nn::{Sequential, SequentialConfig, Trainable};
use scanbench_detectors::pallet::{
    DetectorConfig, ImageConfig, PalletClassifier, PalletDetector, PalletTracker, ProposalConfig,
    ScanImage, TrackerConfig, classifier_config, patch_net_config, propose, shown_track_poses,
    window_points,
};
use scanbench_sim::record::Simulator;
use scanbench_sim::scenario::recipe::{Overrides, Recipe};

/// A seeded network whose biases are drawn uniformly from ±0.1 instead of
/// [`Sequential::new`]'s zeros, as a trained net's are not zero. What the convolutions may skip
/// depends on the biases, not on the kernels: with zero biases every ReLU output away from the
/// scan's pixels is zero, so the padding is background too. Before the layers were told their
/// input's background, zero biases let the second convolution skip what a trained net computed
/// (the bench then timed 7.1 ms for 11.4 ms).
pub fn with_nonzero_biases(config: SequentialConfig, seed: u64) -> Sequential {
    let mut net = Sequential::new(config, seed).expect("net");
    let mut rng = StdRng::seed_from_u64(seed ^ 0xb1a5);
    for p in net.params_mut().iter_mut().filter(|p| p.name.ends_with("/bias")) {
        p.value.iter_mut().for_each(|v| *v = rng.random_range(-0.1..0.1));
    }
    net
}

/// The scans of the 40-frame `pallet_tracks` path `index` (index 3: two pallets).
fn pallet_path(index: u32) -> Vec<scanbench_types::LaserScan> {
    let recipe = Recipe::builtin("pallet_tracks").expect("recipe");
    let overrides = Overrides { recordings: None, frames_per_recording: None };
    let s = recipe.scenario(0, index, overrides).expect("scenario");
    let mut sim = Simulator::new(&s).expect("simulator");
    let mut scans = Vec::new();
    while let Some(frame) = sim.next_frame().expect("frame") {
        scans.push(frame.robot.scan);
    }
    scans
}

/// Frame 16 of path 0: about 3.5 m from the pallet.
fn pallet_scan() -> scanbench_types::LaserScan {
    pallet_path(0).swap_remove(15)
}

/// One frame of the pipeline as the experiment runs it: detection (with the classifier stage),
/// a tracker step, and the pose of every shown track.
fn frame(
    det: &PalletDetector,
    tracker: &mut PalletTracker,
    scan: &scanbench_types::LaserScan,
) -> usize {
    let detections = det.detect(scan);
    track(det, tracker, scan, &detections)
}

/// The rest of a frame once its detections are known: the tracker step and the poses.
fn track(
    det: &PalletDetector,
    tracker: &mut PalletTracker,
    scan: &scanbench_types::LaserScan,
    detections: &[scanbench_detectors::pallet::ScoredBox],
) -> usize {
    tracker.step(detections);
    let points = window_points(scan, &det.config.image);
    shown_track_poses(&tracker.tracks(), &points, &det.config.image).len()
}

/// Registers the `pallets` group.
pub fn group(c: &mut Criterion) {
    let scan = pallet_scan();
    let img = ImageConfig::thesis();
    let props = ProposalConfig::default();
    let mut g = c.benchmark_group("pallets");
    g.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    g.bench_function("image/s3000_761_250px", |b| {
        b.iter(|| ScanImage::from_scan(black_box(&scan), &img))
    });
    let n_props = propose(&scan, &img, &props).len();
    g.bench_function(format!("proposals/s3000_761_{n_props}_boxes"), |b| {
        b.iter(|| propose(black_box(&scan), &img, &props))
    });
    let config = DetectorConfig {
        image: img,
        proposals: props,
        patch: 32,
        score_threshold: 0.5,
        nms_overlap: 0.3,
    };
    for (name, filters, hidden) in [("ci_8x16", 8, 16), ("thesis_40x64", 40, 64)] {
        let net = with_nonzero_biases(patch_net_config(32, filters, hidden), 5);
        let det = PalletDetector { net, config, classifier: None };
        g.bench_with_input(BenchmarkId::new("detect_scan", name), &name, |b, _| {
            b.iter(|| det.detect(black_box(&scan)))
        });
    }
    // The classifier stage on one detected box (masking, resampling to the canvas, the net).
    let image = ScanImage::from_scan(&scan, &img);
    let boxes: Vec<_> = propose(&scan, &img, &props).into_iter().take(1).collect();
    for (name, canvas, k, filters) in
        [("ci_64_k5x8", 64, 5, 8), ("standard_125_k10x25", 125, 10, 25)]
    {
        let net = with_nonzero_biases(classifier_config(canvas, k, filters, 5), 6);
        let clf = PalletClassifier { net, canvas, threshold: 0.5 };
        g.bench_with_input(BenchmarkId::new("classify_box", name), &name, |b, _| {
            b.iter(|| clf.probabilities(black_box(&image), &boxes).expect("forward"))
        });
    }
    // Whole frames: one 40-frame path per bench iteration, with a fresh tracker.
    let paths = [("1_pallet", pallet_path(0)), ("2_pallets", pallet_path(3))];
    g.sample_size(10);
    for (name, filters, hidden, canvas, k, cf) in
        [("ci", 8, 16, 64, 5, 8), ("standard", 40, 64, 125, 10, 25)]
    {
        let net = with_nonzero_biases(patch_net_config(32, filters, hidden), 5);
        let cnet = with_nonzero_biases(classifier_config(canvas, k, cf, 5), 6);
        let classifier = Some(PalletClassifier { net: cnet, canvas, threshold: 0.0 });
        let det = PalletDetector {
            net,
            config: DetectorConfig { score_threshold: 0.0, ..config },
            classifier,
        };
        for (pname, scans) in &paths {
            g.throughput(criterion::Throughput::Elements(scans.len() as u64));
            g.bench_function(
                BenchmarkId::new(format!("path_{}_frames/{name}", scans.len()), pname),
                |b| {
                    b.iter(|| {
                        let mut tracker = PalletTracker::new(TrackerConfig::default());
                        scans.iter().map(|s| frame(&det, &mut tracker, black_box(s))).sum::<usize>()
                    })
                },
            );
            // As the experiment runs a recorded path: the frames detected ahead, shared out
            // among the cores ([`PalletDetector::detect_frames`]), then tracked in order.
            g.bench_function(
                BenchmarkId::new(format!("path_{}_frames_ahead/{name}", scans.len()), pname),
                |b| {
                    b.iter(|| {
                        let mut tracker = PalletTracker::new(TrackerConfig::default());
                        let per_frame = det.detect_frames(black_box(scans));
                        scans
                            .iter()
                            .zip(per_frame)
                            .map(|(s, d)| track(&det, &mut tracker, s, &d))
                            .sum::<usize>()
                    })
                },
            );
        }
    }
    g.finish();
}
