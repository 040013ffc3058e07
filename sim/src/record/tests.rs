use super::*;
use crate::scenario::recipe::{Overrides, Recipe};
use scanbench_types::HitKind;

fn corridor(noise: bool, frames: u32) -> Scenario {
    let src = format!(
        r#"
scene = "leon_home_corridor"
seed = 11
frames = {frames}
rtls = true
robot = {{ mount = "x0_3" }}
sensor = {{ preset = "urg-04lx", mount = "front_laser", noise = {noise} }}
[[people]]
id = 1
start = "p1"
tagged = true
[[people]]
id = 2
start = "p3"
motion = {{ mode = "waypoints", points = ["p4"] }}
"#
    );
    Scenario::from_toml_str(&src, "corridor").unwrap()
}

#[test]
fn noise_free_scan_equals_its_truth() {
    let mut sim = Simulator::new(&corridor(false, 3)).unwrap();
    let f = sim.next_frame().unwrap().unwrap();
    assert_eq!(f.robot.scan.ranges.len(), f.truth.scan.beams.len());
    for (r, b) in f.robot.scan.ranges.iter().zip(&f.truth.scan.beams) {
        if b.hit == HitKind::Nothing {
            assert!(r.is_infinite());
        } else {
            assert!((r - b.range_m).abs() <= 0.0005 + 1e-6, "{r} vs {}", b.range_m);
        }
    }
}

#[test]
fn legs_are_seen_at_their_true_distance() {
    let mut sim = Simulator::new(&corridor(false, 1)).unwrap();
    let f = sim.next_frame().unwrap().unwrap();
    let person = f.truth.people.iter().find(|p| p.id == 1).unwrap();
    let sensor = f.truth.sensor_pose_in_world.translation();
    let mut seen = 0;
    for (i, b) in f.truth.scan.beams.iter().enumerate() {
        let leg = match b.hit {
            HitKind::LeftLeg { person: 1 } => person.left_leg,
            HitKind::RightLeg { person: 1 } => person.right_leg,
            _ => continue,
        };
        seen += 1;
        let angle = f.truth.sensor_pose_in_world.yaw_rad + f.robot.scan.beam_angle(i);
        let hit = sensor + Point2::new(angle.cos(), angle.sin()) * f64::from(b.range_m);
        assert!((hit.dist(leg) - person.leg_radius_m).abs() < 1e-4);
    }
    assert!(seen >= 4, "person 1 at p1 should be hit by several beams, got {seen}");
}

use scanbench_types::Point2;

#[test]
fn same_scenario_gives_identical_frames_and_rtls_runs_at_10_hz() {
    let a: Vec<Frame> = Simulator::new(&corridor(true, 12)).unwrap().map(|f| f.unwrap()).collect();
    let b: Vec<Frame> = Simulator::new(&corridor(true, 12)).unwrap().map(|f| f.unwrap()).collect();
    assert_eq!(a, b);
    assert_eq!(a.len(), 12);
    for (k, f) in a.iter().enumerate() {
        assert_eq!(f.index as usize, k);
        assert!((f.stamp_s - k as f64 / 10.0).abs() < 1e-12);
        assert_eq!(f.rtls.len(), 1, "one tag, one reading per 10 Hz frame");
        assert_eq!(f.rtls[0].person, 1);
    }
    // Person 2 walks from p3 towards p4 (0.8 m east).
    let start = a[0].truth.people[1].center;
    let end = a[11].truth.people[1].center;
    assert!(end.x > start.x + 0.15, "{start:?} -> {end:?}");
    let mut other = corridor(true, 12);
    other.seed = 12;
    let c: Vec<Frame> = Simulator::new(&other).unwrap().map(|f| f.unwrap()).collect();
    assert_ne!(a[0].robot.scan.ranges, c[0].robot.scan.ranges, "noise follows the seed");
}

#[test]
fn truck_drives_towards_the_pallet_with_drifting_odometry() {
    let recipe = Recipe::builtin("pallet_tracks").unwrap();
    let s = recipe.scenario(4, 0, Overrides::default()).unwrap();
    let frames: Vec<Frame> = Simulator::new(&s).unwrap().map(|f| f.unwrap()).collect();
    assert_eq!(frames.len(), 40);
    let first = &frames[0];
    let last = &frames[39];
    let driven = first
        .truth
        .robot_pose_in_world
        .translation()
        .dist(last.truth.robot_pose_in_world.translation());
    assert!((3.0..4.3).contains(&driven), "drove {driven} m");
    let odo = last.robot.odometry.pose.translation();
    let err = odo.dist(last.truth.robot_pose_in_world.translation());
    assert!(err < 0.3, "odometry error {err} m");
    let pallet_beams = |f: &Frame| {
        f.truth.scan.beams.iter().filter(|b| matches!(b.hit, HitKind::Pallet { pallet: 1 })).count()
    };
    assert!(pallet_beams(first) > 0);
    assert!(pallet_beams(last) > pallet_beams(first), "the pallet grows as the truck nears it");
    assert_eq!(first.truth.pallets.len(), 1);
}
