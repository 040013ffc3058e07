//! Criterion group `track`: one tracker step with 1, 10 and 50 live tracks: PeTra's people
//! tracker (Kalman in metres, Hungarian on distance) and the thesis' pallet tracker (Kalman in
//! image space, Hungarian on 1 − IoU, track management).

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput};
use scanbench_detectors::pallet::{PalletTracker, TrackerConfig as PalletCfg};
use scanbench_detectors::petra::{Tracker, TrackerConfig};
use scanbench_types::Detection;

/// Registers the `track` group.
pub fn group(c: &mut Criterion) {
    let mut g = c.benchmark_group("track");
    g.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    for n in [1usize, 10, 50] {
        g.throughput(Throughput::Elements(n as u64));
        let people: Vec<Detection> = (0..n)
            .map(|k| Detection { x_m: (k % 10) as f64, y_m: (k / 10) as f64, score: 0.9 })
            .collect();
        let mut tracker = Tracker::new(TrackerConfig::default()).expect("tracker");
        let mut t = 0.0;
        tracker.update(t, &people, &[]).expect("first update");
        g.bench_with_input(BenchmarkId::new("petra_people", format!("{n}_tracks")), &n, |b, _| {
            b.iter(|| {
                t += 0.1;
                tracker.update(t, black_box(&people), &[]).expect("update")
            })
        });
        let boxes = scanbench::perf::scaling::grid_boxes(n);
        let mut pallets = PalletTracker::new(PalletCfg::default());
        pallets.step(&boxes);
        g.bench_with_input(BenchmarkId::new("pallet_boxes", format!("{n}_tracks")), &n, |b, _| {
            b.iter(|| pallets.step(black_box(&boxes)))
        });
    }
    g.finish();
}
