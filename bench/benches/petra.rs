//! Criterion group `petra`: the PeTra pipeline on one 682-beam URG-04LX scan of a corridor with
//! two people — rasterise, U-Net forward, post-processing, tracker step, and the whole
//! scan-to-tracks step (target: ≤ 15 ms median on 2 cores). Uses the published bootstrapping
//! model when `../shared/petra_models/` is present, else a seeded U-Net of the same shape (the
//! cost is the same; only the post-processing input differs).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput};
use scanbench_detectors::nn::{UNet, UNetConfig};
use scanbench_detectors::petra::{
    GridMap, LegProbabilityModel, OccupancyConfig, PetraConfig, PetraDetector, PostprocessConfig,
    Tracker, TrackerConfig, people_from_probabilities, sigmoid_map,
};
use scanbench_types::{Detection, LaserScan, Point2};

const MODEL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../shared/petra_models/petra_bootstrapping.safetensors"
);

/// A 2 m wide corridor closed 4.5 m ahead, two people (legs r = 6 cm, 30 cm apart).
fn corridor_scan() -> LaserScan {
    let n = 682;
    let (angle_min, inc) = (-2.086_214_f32, 0.006_136_f32);
    let discs: Vec<(Point2, f64)> = [Point2::new(1.8, 0.3), Point2::new(3.0, -0.4)]
        .iter()
        .flat_map(|&p| [(p + Point2::new(0.0, 0.15), 0.06), (p + Point2::new(0.0, -0.15), 0.06)])
        .collect();
    let ranges = (0..n)
        .map(|i| {
            let a = angle_min as f64 + inc as f64 * i as f64;
            let d = Point2::new(a.cos(), a.sin());
            let mut best = f64::INFINITY;
            if d.x > 1e-9 {
                best = best.min(4.5 / d.x);
            }
            if d.y.abs() > 1e-9 {
                best = best.min(1.0 / d.y.abs());
            }
            for &(c, r) in &discs {
                let b = d.dot(c);
                let q = b * b - (c.dot(c) - r * r);
                if q >= 0.0 && b - q.sqrt() > 0.0 {
                    best = best.min(b - q.sqrt());
                }
            }
            if best <= 5.6 { best as f32 } else { f32::INFINITY }
        })
        .collect();
    LaserScan {
        stamp_s: 0.0,
        frame_id: "laser".into(),
        angle_min,
        angle_max: angle_min + inc * (n - 1) as f32,
        angle_increment: inc,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.02,
        range_max: 5.6,
        ranges,
        intensities: vec![],
    }
}

fn unet() -> UNet {
    UNet::load_keras(MODEL, UNetConfig::petra())
        .or_else(|_| UNet::new(UNetConfig::petra(), 7))
        .expect("PeTra U-Net builds")
}

/// Registers the group.
pub fn group(c: &mut Criterion) {
    let scan = corridor_scan();
    let cfg = PetraConfig::corrected();
    let geo = cfg.occupancy;
    let mut g = c.benchmark_group("petra");
    g.sample_size(20).measurement_time(Duration::from_secs(5));

    g.throughput(Throughput::Elements(scan.len() as u64));
    let mut map = GridMap::zeros(geo.size_px);
    g.bench_function("rasterise/urg682_256px", |b| {
        b.iter(|| geo.rasterise_into(black_box(&scan), &mut map).unwrap())
    });

    g.throughput(Throughput::Elements(1));
    let occupancy = geo.rasterise(&scan).unwrap();
    let mut net = unet();
    g.bench_function("unet_forward/256px_b1", |b| {
        b.iter(|| net.leg_logits(black_box(&occupancy)).unwrap())
    });

    let probabilities = sigmoid_map(&net.leg_logits(&occupancy).unwrap());
    let post = PostprocessConfig::corrected();
    g.bench_function("postprocess/256px_corrected", |b| {
        b.iter(|| people_from_probabilities(black_box(&probabilities), &geo, &post).unwrap())
    });
    let (orig_geo, orig_post) =
        (OccupancyConfig::petra_compatible(), PostprocessConfig::original());
    g.bench_function("postprocess/256px_original_contours", |b| {
        b.iter(|| people_from_probabilities(black_box(&probabilities), &orig_geo, &orig_post))
    });

    let people: Vec<Detection> = (0..5)
        .map(|k| Detection { x_m: 1.0 + 0.7 * k as f64, y_m: 0.2 * k as f64, score: 0.9 })
        .collect();
    let mut tracker = Tracker::new(TrackerConfig::default()).unwrap();
    let mut t = 0.0;
    g.bench_function("tracker_step/5_people", |b| {
        b.iter(|| {
            t += 0.1;
            tracker.update(t, black_box(&people), &[]).unwrap()
        })
    });

    let mut detector = PetraDetector::new(cfg, unet()).unwrap();
    let mut tracker = Tracker::new(TrackerConfig::default()).unwrap();
    let mut t = 0.0;
    g.bench_function("scan_to_tracks/urg682_256px", |b| {
        b.iter(|| {
            t += 0.1;
            let out = detector.detect(black_box(&scan), None).unwrap();
            let people = out.in_laser.person_detections();
            tracker.update(t, &people, &out.in_laser.unpaired_leg_detections()).unwrap()
        })
    });
    g.finish();
}
