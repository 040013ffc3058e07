//! Criterion group `world`: one 0.1 s crowd step (social force, gait, leg guard) with 1, 10, 50
//! and 100 people wandering a 20 m × 20 m hall towards random goals (the fixture of
//! `scanbench perf scaling`).

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput};
use scanbench::perf::scaling::hall_crowd;

/// Registers the `world` group.
pub fn group(c: &mut Criterion) {
    let mut g = c.benchmark_group("world");
    g.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    for n in [1usize, 10, 50, 100] {
        let (scene, mut crowd) = hall_crowd(n);
        crowd.validate(&scene).expect("valid start");
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(
            BenchmarkId::new("crowd_step_0.1s", format!("{n}_people")),
            &n,
            |b, _| b.iter(|| crowd.step(black_box(0.1), &scene, None).expect("step")),
        );
    }
    g.finish();
}
