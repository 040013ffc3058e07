//! The rapier query-pipeline caster against the f64 reference and the fast caster, on random
//! planar scenes (through `World::from_planar`) and on the builtin scenes with legs.

use crate::props::{build, config, shape, xy};
use crate::scenes::{Tolerance, compare_pair, preset_beams};
use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use scanbench_sim::cast::fast::FastCaster;
use scanbench_sim::cast::rapier::RapierCaster;
use scanbench_sim::cast::reference::ReferenceCaster;
use scanbench_sim::cast::{BeamTable, CastHit, Caster};
use scanbench_sim::plane::PlanarScene;
use scanbench_sim::scene::Scene;
use scanbench_sim::world::World;
use scanbench_types::{HitKind, Point2, Pose2};
use std::f64::consts::PI;

/// rapier intersects in f32: 1e-4 m where that is well conditioned; at grazing incidence its
/// line-line parameters (dot products, error ∝ t / cos²) and its ray-ball discriminant (error
/// ∝ t² / (r·cos)) lose more (measured: 5.9e-4 m at cos 0.043, 6 m out; 2e-4 m on a 6 cm leg
/// at cos 0.13, 5.9 m out), so there the bound is 1e-6 times those (≈ 8 f32 ulps).
const RAPIER: Tolerance = Tolerance { range_m: 1e-4, f32_conditioning: 1e-6, incidence: 1e-3 };

/// Reference, fast and rapier scans from one pose; fails on any difference that is not a tie.
fn check_three(
    world: &mut World,
    height_m: f64,
    planar: &PlanarScene,
    pose: Pose2,
    beams: &BeamTable,
    max_range_m: f64,
) -> Result<(), String> {
    let reference = ReferenceCaster::new(planar);
    let (mut exact, mut fast, mut rapier) = (Vec::new(), Vec::new(), Vec::new());
    reference.clone().cast_scan(pose, beams, max_range_m, &mut exact);
    FastCaster::with_scene(planar).cast_scan(pose, beams, max_range_m, &mut fast);
    RapierCaster::new(world, height_m).cast_scan(pose, beams, max_range_m, &mut rapier);
    let pairs: [(&str, [&[CastHit]; 2], Tolerance); 3] = [
        ("fast vs reference", [&exact, &fast], Tolerance::FAST),
        ("rapier vs reference", [&exact, &rapier], RAPIER),
        ("fast vs rapier", [&fast, &rapier], RAPIER),
    ];
    for (what, scans, tol) in pairs {
        let cmp = compare_pair(&reference, pose, beams, max_range_m, scans, tol);
        if let Some(first) = cmp.failures.first() {
            return Err(format!(
                "{what} at {pose:?}: {} failures, first {first}",
                cmp.failures.len()
            ));
        }
        if cmp.ties * 20 > cmp.beams {
            return Err(format!("{what} at {pose:?}: {} ties of {} beams", cmp.ties, cmp.beams));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(48, 0x4a91_e3d2))]

    #[test]
    fn casters_match_rapier_on_random_scenes(
        shapes in prop::collection::vec(shape(), 1..12),
        sensor in (xy(5.0), -PI..PI),
        preset in 0usize..4,
        max_range_m in prop_oneof![3 => 0.5..20.0f64, 1 => Just(f64::INFINITY)],
    ) {
        let planar = build(&shapes);
        let mut world = World::from_planar(&planar).map_err(|e| TestCaseError::reject(e.to_string()))?;
        let pose = Pose2::new(sensor.0.0, sensor.0.1, sensor.1);
        check_three(&mut world, 0.0, &planar, pose, &preset_beams(preset), max_range_m)
            .map_err(TestCaseError::fail)?;
    }
}

/// Four people (eight leg discs, 6 cm radius) standing in the scene's spawn areas.
fn add_legs(world: &mut World, scene: &Scene) {
    let material = scene.material_id("cloth").unwrap_or(0);
    for person in 0..4u32 {
        let Some(area) = scene.spawn_areas.get(person as usize % scene.spawn_areas.len().max(1))
        else {
            return;
        };
        let n = area.polygon.len() as f64;
        let centre = area.polygon.iter().fold(Point2::new(0.0, 0.0), |c, &p| c + p * (1.0 / n));
        let centre = centre + Point2::new(0.3 * person as f64, 0.2 * person as f64);
        for (side, dx) in [(0, -0.1), (1, 0.1)] {
            let label =
                if side == 0 { HitKind::LeftLeg { person } } else { HitKind::RightLeg { person } };
            let id = world.add_disc(label, 0.06, 0.0, 0.9, material).expect("valid leg");
            world
                .set_mover_pose(id, Pose2::new(centre.x + dx, centre.y, 0.0))
                .expect("finite pose");
        }
    }
}

/// How many closed outlines of `planar` wind around `p` (signed crossings of the ray +x).
fn winding_number(planar: &PlanarScene, p: Point2) -> i32 {
    let crossing = |s: &scanbench_sim::plane::Segment| {
        let (a, b) = (s.a - p, s.b - p);
        let left = a.cross(b) > 0.0;
        match (a.y <= 0.0 && b.y > 0.0 && left, b.y <= 0.0 && a.y > 0.0 && !left) {
            (true, _) => 1,
            (_, true) => -1,
            _ => 0,
        }
    };
    planar.segments.iter().filter(|s| !s.two_sided).map(crossing).sum()
}

#[test]
fn casters_match_rapier_on_builtin_scenes() {
    let mut rng = StdRng::seed_from_u64(0x0b1d_5ce2);
    for name in Scene::builtin_names() {
        let scene = Scene::builtin(name).expect("builtin scene loads");
        let mut world = World::new(&scene).expect("builtin scene builds");
        add_legs(&mut world, &scene);
        let mount = scene.sensor_mounts.first();
        let height_m = mount.map_or(0.2, |m| m.height_m);
        let sensor_in_base = mount.map_or(Pose2::IDENTITY, |m| m.pose_in_base);
        let planar = world.planar_at(height_m);
        let b = scene.bounds;
        let mut poses: Vec<Pose2> =
            scene.robot_mounts.iter().map(|m| m.pose_in_world.compose(&sensor_in_base)).collect();
        // Random poses on free floor (a robot is never inside a wall).
        while poses.len() < scene.robot_mounts.len() + 6 {
            let p =
                Point2::new(rng.random_range(b.min.x..b.max.x), rng.random_range(b.min.y..b.max.y));
            if winding_number(&planar, p) == 0 {
                poses.push(Pose2::new(p.x, p.y, rng.random_range(-PI..PI)));
            }
        }
        for (k, pose) in poses.iter().enumerate() {
            let (beams, max_range_m) = match k % 3 {
                0 => (preset_beams(0), 5.6),
                1 => (preset_beams(1), 49.0),
                _ => (preset_beams(2), 30.0),
            };
            if let Err(e) = check_three(&mut world, height_m, &planar, *pose, &beams, max_range_m) {
                panic!("{name}: {e}");
            }
        }
    }
}
