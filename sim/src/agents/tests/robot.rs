use crate::agents::{OdometryNoise, Robot, RobotMotion};
use scanbench_types::{Point2, Pose2};

fn path_robot(noise: OdometryNoise, seed: u64, waypoints: Vec<Point2>) -> Robot {
    Robot::new(Pose2::IDENTITY, RobotMotion::Path { waypoints, speed_mps: 0.5 }, noise, seed)
        .unwrap()
}

#[test]
fn standing_still_reports_no_motion() {
    let mut r =
        Robot::new(Pose2::new(1.0, 2.0, 0.5), RobotMotion::Still, OdometryNoise::default(), 1)
            .unwrap();
    for _ in 0..50 {
        r.step(0.1).unwrap();
    }
    assert_eq!(r.pose_in_world(), Pose2::new(1.0, 2.0, 0.5));
    assert_eq!(r.odometry().pose, Pose2::new(1.0, 2.0, 0.5));
    assert!((r.odometry().stamp_s - 5.0).abs() < 1e-9);
    assert!(r.is_finished());
}

#[test]
fn follows_a_path_at_constant_speed_and_stops_at_its_end() {
    let mut r =
        path_robot(OdometryNoise::ZERO, 1, vec![Point2::new(2.0, 0.0), Point2::new(3.0, 1.5)]);
    let mut speeds = Vec::new();
    for _ in 0..200 {
        r.step(0.1).unwrap();
        speeds.push(r.twist().vx_mps);
    }
    assert!(r.is_finished());
    let end = r.pose_in_world().translation();
    assert!(end.dist(Point2::new(3.0, 1.5)) < 0.05, "stopped at {end:?}");
    // Straight first metre at exactly the set speed.
    assert!(speeds[..15].iter().all(|v| (v - 0.5).abs() < 1e-9), "{:?}", &speeds[..15]);
    assert_eq!(*speeds.last().unwrap(), 0.0);
}

#[test]
fn zero_noise_odometry_equals_truth() {
    let mut r = path_robot(
        OdometryNoise::ZERO,
        3,
        vec![Point2::new(1.0, 0.0), Point2::new(2.0, 1.0), Point2::new(0.0, 2.0)],
    );
    for _ in 0..150 {
        r.step(0.1).unwrap();
        let (o, t) = (r.odometry().pose, r.pose_in_world());
        assert!((o.x_m - t.x_m).abs() < 1e-12 && (o.y_m - t.y_m).abs() < 1e-12);
        assert!((o.yaw_rad - t.yaw_rad).abs() < 1e-12);
        assert!((r.odometry().twist.vx_mps - r.twist().vx_mps).abs() < 1e-9);
    }
}

#[test]
fn drift_grows_with_distance() {
    let (mut at_2m, mut at_8m) = (0.0, 0.0);
    let seeds = 40;
    for seed in 0..seeds {
        let mut r = path_robot(OdometryNoise::default(), seed, vec![Point2::new(8.0, 0.0)]);
        let err = |r: &Robot| r.odometry().pose.translation().dist(r.pose_in_world().translation());
        for _ in 0..40 {
            r.step(0.1).unwrap();
        }
        at_2m += err(&r);
        for _ in 0..120 {
            r.step(0.1).unwrap();
        }
        at_8m += err(&r);
        assert!((r.distance_m() - 8.0).abs() < 1e-6, "drove {} m", r.distance_m());
    }
    let (at_2m, at_8m) = (at_2m / seeds as f64, at_8m / seeds as f64);
    assert!(at_2m > 1e-4, "no drift at 2 m");
    assert!(at_8m > 2.0 * at_2m, "drift {at_2m} m at 2 m vs {at_8m} m at 8 m");
}

#[test]
fn bad_input_is_an_error() {
    let bad_speed =
        RobotMotion::Path { waypoints: vec![Point2::new(1.0, 0.0)], speed_mps: f64::NAN };
    assert!(Robot::new(Pose2::IDENTITY, bad_speed, OdometryNoise::ZERO, 0).is_err());
    let empty = RobotMotion::Path { waypoints: vec![], speed_mps: 1.0 };
    assert!(Robot::new(Pose2::IDENTITY, empty, OdometryNoise::ZERO, 0).is_err());
    let noise = OdometryNoise { trans_var_m2_per_m: -1.0, ..OdometryNoise::ZERO };
    assert!(Robot::new(Pose2::IDENTITY, RobotMotion::Still, noise, 0).is_err());
    let mut r = Robot::new(Pose2::IDENTITY, RobotMotion::Still, OdometryNoise::ZERO, 0).unwrap();
    assert!(r.step(-0.1).is_err());
}
