use crate::agents::{AgentError, Crowd, Motion, Person, PersonParams, PersonSpec, RobotDisc};
use crate::plane::{Disc, PlanarScene, Segment};
use proptest::prelude::*;
use scanbench_types::{HitKind, Point2, Pose2};

/// A closed CCW rectangle as seen from outside (an obstacle).
fn box_ccw(x0: f64, y0: f64, x1: f64, y1: f64, label: HitKind) -> Vec<Segment> {
    let c = [Point2::new(x0, y0), Point2::new(x1, y0), Point2::new(x1, y1), Point2::new(x0, y1)];
    (0..4)
        .map(|k| Segment { a: c[k], b: c[(k + 1) % 4], two_sided: false, label, material: 0 })
        .collect()
}

/// A 6 m × 4 m room (walls two-sided) with a box and a round table foot.
fn room() -> (PlanarScene, Vec<Point2>) {
    let poly = vec![
        Point2::new(0.0, 0.0),
        Point2::new(6.0, 0.0),
        Point2::new(6.0, 4.0),
        Point2::new(0.0, 4.0),
    ];
    let mut segments: Vec<Segment> = (0..4)
        .map(|k| Segment {
            a: poly[k],
            b: poly[(k + 1) % 4],
            two_sided: true,
            label: HitKind::Wall,
            material: 0,
        })
        .collect();
    segments.extend(box_ccw(2.5, 1.5, 3.5, 2.5, HitKind::Furniture));
    let discs = vec![Disc {
        center: Point2::new(1.2, 3.0),
        radius_m: 0.2,
        label: HitKind::Furniture,
        material: 0,
    }];
    (PlanarScene { segments, discs }, poly)
}

/// Asserts the invariant: no leg disc intersects a segment or a static disc, and no two legs
/// overlap.
fn assert_invariant(crowd: &Crowd, scene: &PlanarScene) {
    let legs = crowd.planar();
    for (i, l) in legs.iter().enumerate() {
        for s in &scene.segments {
            let ab = s.b - s.a;
            let t = ((l.center - s.a).dot(ab) / ab.dot(ab)).clamp(0.0, 1.0);
            let d = l.center.dist(s.a + ab * t);
            assert!(
                d > l.radius_m,
                "{:?} intersects a segment ({d} m) at t={}",
                l.label,
                crowd.time_s()
            );
        }
        for d in &scene.discs {
            assert!(l.center.dist(d.center) > l.radius_m + d.radius_m, "{:?} in a disc", l.label);
        }
        for m in &legs[i + 1..] {
            let d = l.center.dist(m.center);
            assert!(d > l.radius_m + m.radius_m, "{:?} and {:?} overlap ({d} m)", l.label, m.label);
        }
    }
    // The boxed obstacle's interior holds no leg either.
    for l in &legs {
        let inside = (2.5..=3.5).contains(&l.center.x) && (1.5..=2.5).contains(&l.center.y);
        assert!(!inside, "{:?} inside the box", l.label);
    }
}

fn walker(id: u32, from: Point2, to: Point2) -> PersonSpec {
    let yaw = (to - from).y.atan2((to - from).x);
    PersonSpec::new(
        id,
        Pose2::new(from.x, from.y, yaw),
        Motion::Waypoints { points: vec![to], looped: false },
    )
}

#[test]
fn two_people_walking_at_each_other_pass_without_overlap() {
    let a = walker(0, Point2::new(0.0, 0.05), Point2::new(8.0, 0.05));
    let b = walker(1, Point2::new(8.0, -0.05), Point2::new(0.0, -0.05));
    let mut crowd =
        Crowd::new(vec![Person::from_spec(a, 1).unwrap(), Person::from_spec(b, 2).unwrap()])
            .unwrap();
    let empty = PlanarScene::default();
    let mut min_body = f64::INFINITY;
    let mut max_lateral: f64 = 0.0;
    for _ in 0..200 {
        crowd.step(0.05, &empty, None).unwrap();
        let t = crowd.truth();
        min_body = min_body.min(t[0].center.dist(t[1].center));
        max_lateral = max_lateral.max((t[0].center.y - t[1].center.y).abs());
        assert_invariant(&crowd, &empty);
    }
    let t = crowd.truth();
    assert!(t[0].center.dist(Point2::new(8.0, 0.05)) < 0.5, "person 0 at {:?}", t[0].center);
    assert!(t[1].center.dist(Point2::new(0.0, -0.05)) < 0.5, "person 1 at {:?}", t[1].center);
    // They swerved: bodies never closer than the projection's two body radii.
    assert!(min_body >= 0.44 - 1e-9, "bodies {min_body} m apart");
    assert!(max_lateral > 0.4, "no sidestep ({max_lateral} m)");
}

#[test]
fn people_avoid_a_standing_robot() {
    let p = walker(3, Point2::new(0.0, 0.1), Point2::new(6.0, 0.1));
    let mut crowd = Crowd::new(vec![Person::from_spec(p, 5).unwrap()]).unwrap();
    let robot = RobotDisc { pose_in_world: Pose2::new(3.0, 0.0, 0.0), radius_m: 0.3 };
    let empty = PlanarScene::default();
    let mut min_gap = f64::INFINITY;
    for _ in 0..240 {
        crowd.step(0.05, &empty, Some(robot)).unwrap();
        for leg in crowd.planar() {
            min_gap = min_gap.min(leg.center.dist(Point2::new(3.0, 0.0)) - 0.3 - leg.radius_m);
        }
    }
    assert!(min_gap > 0.0, "a leg touched the robot ({min_gap} m)");
    assert!(crowd.truth()[0].center.x > 5.0, "did not get past the robot");
}

#[test]
fn walking_into_a_wall_stops_short() {
    let (scene, _) = room();
    let p = walker(0, Point2::new(1.0, 1.0), Point2::new(-2.0, 1.0));
    let mut crowd = Crowd::new(vec![Person::from_spec(p, 8).unwrap()]).unwrap();
    crowd.validate(&scene).unwrap();
    for _ in 0..100 {
        crowd.step(0.05, &scene, None).unwrap();
        assert_invariant(&crowd, &scene);
    }
    assert!(crowd.truth()[0].center.x > 0.2);
}

#[test]
fn planar_labels_and_truth() {
    let spec = PersonSpec::new(7, Pose2::new(1.0, 1.0, 0.0), Motion::Standing);
    let crowd = Crowd::new(vec![Person::from_spec(spec, 3).unwrap()]).unwrap();
    let discs = crowd.planar();
    assert_eq!(discs[0].label, HitKind::LeftLeg { person: 7 });
    assert_eq!(discs[1].label, HitKind::RightLeg { person: 7 });
    let t = crowd.truth()[0];
    assert_eq!((t.left_leg, t.right_leg), (discs[0].center, discs[1].center));
    assert!((0.05..0.08).contains(&t.leg_radius_m));
    let json = serde_json_like(&t);
    assert!(json.contains("left_leg"));
}

/// Serialises through `toml` (a serde format the crate already depends on).
fn serde_json_like(t: &crate::agents::PersonTruth) -> String {
    toml::to_string(t).unwrap()
}

#[test]
fn bad_input_is_an_error() {
    let (scene, _) = room();
    let inside_wall = PersonSpec::new(1, Pose2::new(0.05, 2.0, 0.0), Motion::Standing);
    let crowd = Crowd::new(vec![Person::from_spec(inside_wall, 1).unwrap()]).unwrap();
    assert!(matches!(crowd.validate(&scene), Err(AgentError::LegInObstacle { person: 1, .. })));
    let a = PersonSpec::new(2, Pose2::new(1.0, 1.0, 0.0), Motion::Standing);
    let b = PersonSpec::new(2, Pose2::new(3.0, 1.0, 0.0), Motion::Standing);
    let people = vec![Person::from_spec(a.clone(), 1).unwrap(), Person::from_spec(b, 1).unwrap()];
    assert!(matches!(Crowd::new(people), Err(AgentError::DuplicateId { id: 2, .. })));
    let on_top = PersonSpec { id: 3, ..a.clone() };
    let c =
        Crowd::new(vec![Person::from_spec(a, 1).unwrap(), Person::from_spec(on_top, 2).unwrap()])
            .unwrap();
    assert!(matches!(c.validate(&scene), Err(AgentError::LegsOverlap { .. })));
    let empty_route =
        PersonSpec::new(4, Pose2::IDENTITY, Motion::Waypoints { points: vec![], looped: false });
    assert!(Person::from_spec(empty_route, 1).is_err());
    let nan = PersonSpec::new(5, Pose2::new(f64::NAN, 0.0, 0.0), Motion::Standing);
    assert!(Person::from_spec(nan, 1).is_err());
    let flat = Motion::RandomGoals {
        room: vec![Point2::new(0.0, 0.0), Point2::new(1.0, 0.0)],
        min_pause_s: 0.0,
        max_pause_s: 1.0,
    };
    assert!(Person::from_spec(PersonSpec::new(6, Pose2::IDENTITY, flat), 1).is_err());
    let mut c2 = Crowd::new(vec![]).unwrap();
    assert!(c2.step(f64::NAN, &scene, None).is_err());
    let slow = PersonParams {
        desired_speed_mps: -1.0,
        ..PersonParams::draw(&mut <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(1))
    };
    let spec =
        PersonSpec { params: Some(slow), ..PersonSpec::new(8, Pose2::IDENTITY, Motion::Standing) };
    assert!(Person::from_spec(spec, 1).is_err());
}

fn random_crowd(seed: u64, n: u32, poly: &[Point2]) -> Crowd {
    let starts = [
        Point2::new(1.0, 1.0),
        Point2::new(5.0, 1.0),
        Point2::new(5.0, 3.0),
        Point2::new(1.0, 2.0),
    ];
    let people = (0..n)
        .map(|id| {
            let motion =
                Motion::RandomGoals { room: poly.to_vec(), min_pause_s: 0.0, max_pause_s: 2.0 };
            let s = starts[id as usize];
            Person::from_spec(
                PersonSpec::new(id, Pose2::new(s.x, s.y, 0.0), motion),
                seed * 31 + u64::from(id),
            )
            .unwrap()
        })
        .collect();
    Crowd::new(people).unwrap()
}

#[test]
fn same_seed_same_trajectories() {
    let (scene, poly) = room();
    let run = || {
        let mut c = random_crowd(11, 3, &poly);
        for _ in 0..100 {
            c.step(0.1, &scene, None).unwrap();
        }
        c.truth()
            .iter()
            .flat_map(|t| [t.center.x.to_bits(), t.left_leg.y.to_bits()])
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

/// A person wandering between random goals of a furnished 6 m × 4 m room walks at human speeds
/// between pauses: it neither creeps (the walls' repulsion once held people at 0.1-0.3 m/s just
/// outside their goals) nor runs past its desired speed.
#[test]
fn a_wanderer_walks_at_walking_speed() {
    let (scene, poly) = room();
    for seed in 0..4 {
        let mut crowd = random_crowd(seed, 1, &poly);
        let v0 = crowd.people()[0].params().desired_speed_mps;
        let (dt, mut moving, mut sum, mut peak) = (0.1, 0usize, 0.0, 0.0f64);
        for _ in 0..600 {
            crowd.step(dt, &scene, None).unwrap();
            let v = crowd.truth()[0].velocity.norm();
            peak = peak.max(v);
            if v > 0.2 {
                moving += 1;
                sum += v;
            }
        }
        let mean_moving = sum / moving.max(1) as f64;
        assert!(moving > 300, "seed {seed}: moving in only {moving} of 600 steps");
        assert!(mean_moving > 0.5 * v0, "seed {seed}: mean {mean_moving:.2} m/s, v0 {v0:.2}");
        assert!(peak > 0.85 * v0 && peak < 1.35 * v0, "seed {seed}: peak {peak:.2}, v0 {v0:.2}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]
    /// Over random seeds, four people wandering a box room with an obstacle never put a leg into
    /// a wall, the obstacle, or another leg.
    #[test]
    fn legs_never_enter_walls_or_each_other(seed in 0u64..10_000) {
        let (scene, poly) = room();
        let mut crowd = random_crowd(seed, 4, &poly);
        crowd.validate(&scene).unwrap();
        let mut moved = 0.0;
        let start = crowd.truth();
        for _ in 0..400 {
            crowd.step(0.05, &scene, None).unwrap();
            assert_invariant(&crowd, &scene);
        }
        for (a, b) in start.iter().zip(crowd.truth()) {
            moved += a.center.dist(b.center);
        }
        prop_assert!(moved > 1.0, "nobody moved");
    }
}

#[test]
fn person_spec_from_toml() {
    let text = r#"
id = 2
start = { x_m = 1.0, y_m = 2.0, yaw_rad = 0.0 }
motion = { mode = "waypoints", points = [{ x = 3.0, y = 2.0 }], looped = false }
"#;
    let spec: PersonSpec = toml::from_str(text).unwrap();
    assert_eq!(
        spec.motion,
        Motion::Waypoints { points: vec![Point2::new(3.0, 2.0)], looped: false }
    );
    let standing: PersonSpec =
        toml::from_str("id = 3\nstart = { x_m = 0.0, y_m = 0.0, yaw_rad = 0.0 }\nmotion = { mode = \"standing\" }\n").unwrap();
    assert_eq!(standing.motion, Motion::Standing);
    assert!(toml::from_str::<PersonSpec>("id = 3\nstart = { x_m = 0.0, y_m = 0.0, yaw_rad = 0.0 }\nmotion = { mode = \"flying\" }\n").is_err());
}
