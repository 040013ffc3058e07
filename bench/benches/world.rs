//! Criterion group `world`: one 0.1 s crowd step (social force, gait, leg guard) with 1, 10, 50
//! and 100 people wandering a 20 m × 20 m hall with pillars, each towards random goals.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput};
use scanbench_sim::agents::{Crowd, Motion, Person, PersonSpec};
use scanbench_sim::plane::{Disc, PlanarScene, Segment};
use scanbench_types::{HitKind, Point2, Pose2};

fn hall() -> (PlanarScene, Vec<Point2>) {
    let poly = vec![
        Point2::new(0.0, 0.0),
        Point2::new(20.0, 0.0),
        Point2::new(20.0, 20.0),
        Point2::new(0.0, 20.0),
    ];
    let segments = (0..4)
        .map(|k| Segment {
            a: poly[k],
            b: poly[(k + 1) % 4],
            two_sided: true,
            label: HitKind::Wall,
            material: 0,
        })
        .collect();
    let discs = (0..16)
        .map(|k| Disc {
            center: Point2::new(2.5 + 5.0 * (k % 4) as f64, 2.5 + 5.0 * (k / 4) as f64),
            radius_m: 0.25,
            label: HitKind::Furniture,
            material: 0,
        })
        .collect();
    (PlanarScene { segments, discs }, poly)
}

fn crowd(n: usize, poly: &[Point2]) -> Crowd {
    let people = (0..n)
        .map(|k| {
            // A 10 × 10 grid of 1.5 m cells clear of the pillars.
            let (i, j) = ((k % 10) as f64, (k / 10) as f64);
            let pose = Pose2::new(1.25 + 1.9 * i, 1.25 + 1.9 * j, 0.0);
            let motion =
                Motion::RandomGoals { room: poly.to_vec(), min_pause_s: 0.5, max_pause_s: 2.0 };
            Person::from_spec(PersonSpec::new(k as u32 + 1, pose, motion), 17 + k as u64)
                .expect("person")
        })
        .collect();
    Crowd::new(people).expect("crowd")
}

/// Registers the `world` group.
pub fn group(c: &mut Criterion) {
    let (scene, poly) = hall();
    let mut g = c.benchmark_group("world");
    g.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    for n in [1usize, 10, 50, 100] {
        let mut cr = crowd(n, &poly);
        cr.validate(&scene).expect("valid start");
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(
            BenchmarkId::new("crowd_step_0.1s", format!("{n}_people")),
            &n,
            |b, _| b.iter(|| cr.step(black_box(0.1), &scene, None).expect("step")),
        );
    }
    g.finish();
}
