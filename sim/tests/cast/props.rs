//! Property tests: random scenes and sensor poses, fast caster against the f64 reference.

use crate::scenes::{Tolerance, compare, disc, polygon, polyline, preset_beams, rect};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use scanbench_sim::cast::fast::FastCaster;
use scanbench_sim::cast::reference::ReferenceCaster;
use scanbench_sim::cast::{BeamTable, Caster};
use scanbench_sim::plane::PlanarScene;
use scanbench_types::{HitKind, Point2, Pose2};
use std::f64::consts::{PI, TAU};

/// One random shape; the label identifies it, so a label match means the same shape was hit.
#[derive(Debug, Clone)]
pub enum Shape {
    Rect {
        center: (f64, f64),
        half: (f64, f64),
        yaw_rad: f64,
    },
    /// Star-shaped CCW polygon: one radius per vertex at evenly spread angles.
    Star {
        center: (f64, f64),
        radii: Vec<f64>,
        phase_rad: f64,
    },
    Polyline {
        points: Vec<(f64, f64)>,
    },
    Disc {
        center: (f64, f64),
        radius_m: f64,
    },
}

pub fn xy(extent: f64) -> impl Strategy<Value = (f64, f64)> {
    (-extent..extent, -extent..extent)
}

pub fn shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        3 => (xy(6.0), (0.02..1.5f64, 0.02..1.5f64), -PI..PI)
            .prop_map(|(center, half, yaw_rad)| Shape::Rect { center, half, yaw_rad }),
        1 => (xy(6.0), prop::collection::vec(0.05..1.5f64, 3..9), -PI..PI)
            .prop_map(|(center, radii, phase_rad)| Shape::Star { center, radii, phase_rad }),
        1 => prop::collection::vec(xy(6.0), 2..6).prop_map(|points| Shape::Polyline { points }),
        3 => (xy(6.0), 0.02..0.5f64).prop_map(|(center, radius_m)| Shape::Disc { center, radius_m }),
    ]
}

pub fn build(shapes: &[Shape]) -> PlanarScene {
    let mut scene = PlanarScene::default();
    for (k, s) in shapes.iter().enumerate() {
        let label = HitKind::Object { object: k as u32 };
        let pt = |(x, y): (f64, f64)| Point2::new(x, y);
        match s {
            Shape::Rect { center, half, yaw_rad } => {
                scene.segments.extend(rect(pt(*center), half.0, half.1, *yaw_rad, label))
            }
            Shape::Star { center, radii, phase_rad } => {
                let n = radii.len() as f64;
                let v: Vec<Point2> = radii
                    .iter()
                    .enumerate()
                    .map(|(i, r)| {
                        pt(*center) + Point2::new(*r, 0.0).rotated(phase_rad + TAU * i as f64 / n)
                    })
                    .collect();
                scene.segments.extend(polygon(&v, label));
            }
            Shape::Polyline { points } => {
                let v: Vec<Point2> = points.iter().map(|&p| pt(p)).collect();
                scene.segments.extend(polyline(&v, label));
            }
            Shape::Disc { center, radius_m } => {
                scene.discs.push(disc(pt(*center), *radius_m, label))
            }
        }
    }
    scene
}

pub fn config(cases: u32, seed: u64) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..Config::default() }
}

/// Casts with both casters and checks every beam; returns (beams, ties).
fn check(
    scene: &PlanarScene,
    pose: Pose2,
    beams: &BeamTable,
    max_range_m: f64,
) -> Result<(usize, usize), TestCaseError> {
    let reference = ReferenceCaster::new(scene);
    let mut fast = FastCaster::with_scene(scene);
    let mut hits = Vec::new();
    fast.cast_scan(pose, beams, max_range_m, &mut hits);
    let cmp = compare(&reference, pose, beams, max_range_m, &hits, Tolerance::FAST);
    prop_assert!(
        cmp.failures.is_empty(),
        "{} failures, first: {}",
        cmp.failures.len(),
        cmp.failures[0]
    );
    Ok((cmp.beams, cmp.ties))
}

proptest! {
    #![proptest_config(config(192, 0x5ca7_be9c))]

    #[test]
    fn fast_matches_reference_on_random_scenes(
        shapes in prop::collection::vec(shape(), 1..14),
        sensor in (xy(5.0), -PI..PI),
        preset in 0usize..4,
        max_range_m in prop_oneof![3 => 0.5..20.0f64, 1 => Just(f64::INFINITY)],
    ) {
        let scene = build(&shapes);
        let pose = Pose2::new(sensor.0.0, sensor.0.1, sensor.1);
        let (beams, ties) = check(&scene, pose, &preset_beams(preset), max_range_m)?;
        // Ties are rare events at corners, not a loophole.
        prop_assert!(ties * 20 <= beams, "{ties} ties out of {beams} beams");
    }

    #[test]
    fn fast_matches_reference_with_irregular_tables(
        shapes in prop::collection::vec(shape(), 1..10),
        sensor in (xy(4.0), -PI..PI),
        steps in prop::collection::vec(1e-3..0.05f64, 1..300),
        start in -4.0..1.0f64,
    ) {
        // Unevenly spaced beams, possibly wrapping past a full turn: the hint-free path.
        let mut angles = vec![start];
        for s in &steps {
            angles.push(angles[angles.len() - 1] + s);
        }
        let beams = BeamTable::from_angles(angles);
        let scene = build(&shapes);
        check(&scene, Pose2::new(sensor.0.0, sensor.0.1, sensor.1), &beams, 15.0)?;
    }

    #[test]
    fn fast_caster_is_reusable_across_poses(
        shapes in prop::collection::vec(shape(), 1..10),
        poses in prop::collection::vec((xy(5.0), -PI..PI), 1..5),
    ) {
        // One caster, several poses and moved discs: same as a fresh caster each time.
        let scene = build(&shapes);
        let beams = preset_beams(0);
        let mut reused = FastCaster::with_scene(&scene);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for ((x, y), yaw) in poses {
            let mut moved = scene.clone();
            for d in &mut moved.discs {
                d.center.x += 0.1 * yaw;
            }
            reused.set_scene(&moved);
            reused.cast_scan(Pose2::new(x, y, yaw), &beams, 5.6, &mut a);
            FastCaster::with_scene(&moved).cast_scan(Pose2::new(x, y, yaw), &beams, 5.6, &mut b);
            prop_assert_eq!(&a, &b);
        }
    }
}
