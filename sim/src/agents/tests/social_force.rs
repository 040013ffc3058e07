use crate::agents::{Crowd, Motion, Person, PersonSpec, SocialForceParams};
use crate::plane::{PlanarScene, Segment};
use scanbench_types::{HitKind, Point2, Pose2};
use std::f64::consts::E;

#[test]
fn circular_case_matches_the_potential() {
    let sf = SocialForceParams::default();
    // A standing neighbour 0.3 m ahead: b = |r| = σ, so |f| = V0/σ · e^-1 = 7/e m/s².
    let f = sf.person_force(
        Point2::new(0.0, 0.0),
        Point2::new(1.0, 0.0),
        Point2::new(0.3, 0.0),
        Point2::default(),
    );
    assert!((f.x + 7.0 / E).abs() < 1e-12 && f.y.abs() < 1e-12, "{f:?}");
    // The same neighbour behind is weighted by c = 1/2.
    let g = sf.person_force(
        Point2::new(0.0, 0.0),
        Point2::new(-1.0, 0.0),
        Point2::new(0.3, 0.0),
        Point2::default(),
    );
    assert!((g.x + 7.0 / (2.0 * E)).abs() < 1e-12);
    // A wall 0.2 m away: |f| = U0/R · e^-1 pointing away from it (U0 = 3 m²/s², R = 0.2 m).
    let wall = Segment {
        a: Point2::new(-1.0, 0.2),
        b: Point2::new(1.0, 0.2),
        two_sided: true,
        label: HitKind::Wall,
        material: 0,
    };
    let w = sf.obstacles_force(Point2::default(), Point2::new(0.0, 1.0), &[wall], &[]);
    let expected = sf.obstacle_strength_m2ps2 / sf.obstacle_range_m / E;
    assert!((expected - 15.0 / E).abs() < 1e-12);
    assert!(w.x.abs() < 1e-12 && (w.y + expected).abs() < 1e-12, "{w:?}");
}

#[test]
fn elliptical_force_is_minus_the_gradient() {
    let sf = SocialForceParams::default();
    let (v0, sigma, dt) = (sf.person_strength_m2ps2, sf.person_range_m, sf.step_time_s);
    let pos_b = Point2::new(1.0, 0.4);
    let vel_b = Point2::new(-0.8, 0.3);
    let potential = |a: Point2| {
        let r = a - pos_b;
        let s = vel_b * dt;
        let sum = r.norm() + (r - s).norm();
        let b = 0.5 * (sum * sum - s.dot(s)).sqrt();
        v0 * (-b / sigma).exp()
    };
    for a in [Point2::new(0.0, 0.0), Point2::new(-0.5, 1.0), Point2::new(2.0, -0.3)] {
        let e = (pos_b - a) * (1.0 / (pos_b - a).norm()); // facing the other: weight 1
        let f = sf.person_force(a, e, pos_b, vel_b);
        let h = 1e-6;
        let gx =
            (potential(a + Point2::new(h, 0.0)) - potential(a - Point2::new(h, 0.0))) / (2.0 * h);
        let gy =
            (potential(a + Point2::new(0.0, h)) - potential(a - Point2::new(0.0, h))) / (2.0 * h);
        assert!((f.x + gx).abs() < 1e-6 && (f.y + gy).abs() < 1e-6, "{f:?} vs -({gx}, {gy})");
    }
}

#[test]
fn relaxation_reaches_the_desired_speed() {
    let spec = PersonSpec::new(
        0,
        Pose2::IDENTITY,
        Motion::Waypoints { points: vec![Point2::new(50.0, 0.0)], looped: false },
    );
    let mut crowd = Crowd::new(vec![Person::from_spec(spec, 1).unwrap()]).unwrap();
    let v0 = crowd.people()[0].params().desired_speed_mps;
    let empty = PlanarScene::default();
    // After τ the velocity has covered 1 - 1/e of the gap; after 10 τ it is there.
    for _ in 0..20 {
        crowd.step(0.025, &empty, None).unwrap();
    }
    let v = crowd.truth()[0].velocity.x;
    assert!((v - v0 * (1.0 - 1.0 / E)).abs() < 0.02 * v0, "{v} after τ, v0 = {v0}");
    for _ in 0..180 {
        crowd.step(0.025, &empty, None).unwrap();
    }
    assert!((crowd.truth()[0].velocity.x - v0).abs() < 1e-3);
}

#[test]
fn standing_people_stay_and_routes_loop() {
    let still = PersonSpec::new(0, Pose2::new(0.0, 0.0, 1.0), Motion::Standing);
    let square = vec![Point2::new(4.0, 0.0), Point2::new(4.0, 3.0), Point2::new(1.0, 3.0)];
    let looping = PersonSpec::new(
        1,
        Pose2::new(1.0, 0.0, 0.0),
        Motion::Waypoints { points: square, looped: true },
    );
    let mut crowd = Crowd::new(vec![
        Person::from_spec(still, 1).unwrap(),
        Person::from_spec(looping, 2).unwrap(),
    ])
    .unwrap();
    let empty = PlanarScene::default();
    let mut visits = 0;
    let mut near_start = false;
    for _ in 0..600 {
        crowd.step(0.05, &empty, None).unwrap();
        let t = crowd.truth();
        assert_eq!(t[0].center, Point2::default());
        let close = t[1].center.dist(Point2::new(4.0, 0.0)) < 0.6;
        if close && !near_start {
            visits += 1;
        }
        near_start = close;
    }
    assert!(visits >= 2, "the loop was not repeated ({visits} visits)");
}
