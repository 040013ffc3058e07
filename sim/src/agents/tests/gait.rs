use crate::agents::{BodyState, FootPhase, Gait, GaitParams};
use proptest::prelude::*;
use scanbench_types::Point2;

fn body_at(x: f64, y: f64, heading_rad: f64, vx: f64, vy: f64) -> BodyState {
    BodyState { position: Point2::new(x, y), heading_rad, velocity: Point2::new(vx, vy) }
}

#[test]
fn walk_ratio_fixture_and_ranges() {
    let p = GaitParams { walk_ratio_m_per_spm: 0.006, ..GaitParams::default() };
    // C = sqrt(60 · 1.0 / 0.006) = 100 steps/min, L = 60 · 1.0 / 100 = 3/5 m.
    assert!((p.cadence_spm(1.0) - 100.0).abs() < 1e-9);
    assert!((p.step_length_m(1.0) - 3.0 / 5.0).abs() < 1e-12);
    for w in [0.0058, 0.0062, 0.0066] {
        let p = GaitParams { walk_ratio_m_per_spm: w, ..GaitParams::default() };
        for v in [1.0, 1.25, 1.5] {
            let c = p.cadence_spm(v);
            assert!((95.0..=125.0).contains(&c), "cadence {c} at {v} m/s, W {w}");
            let l = p.step_length_m(v);
            assert!((0.58..=0.78).contains(&l), "step {l} at {v} m/s, W {w}");
            assert!((l * c / 60.0 - v).abs() < 1e-12);
        }
    }
    // Slow walking hits the cadence floor; the step shortens so v = L·C/60 still holds.
    assert_eq!(p.cadence_spm(0.05), p.min_cadence_spm);
}

#[test]
fn invalid_params_are_errors() {
    let bad = GaitParams { leg_radius_m: f64::NAN, ..GaitParams::default() };
    assert!(bad.validate("t").is_err());
    let overlapping =
        GaitParams { leg_radius_m: 0.08, lateral_separation_m: 0.15, ..GaitParams::default() };
    assert!(overlapping.validate("t").is_err());
    let b = body_at(0.0, 0.0, 0.0, 0.0, 0.0);
    let mut g = Gait::new(GaitParams::default(), &b, 1).unwrap();
    assert!(g.step(0.0, &b).is_err());
    assert!(g.step(f64::NAN, &b).is_err());
}

/// Per step: time, left, right, phases.
type Trace = Vec<(f64, Point2, Point2, [FootPhase; 2])>;

fn walk_straight(params: GaitParams, speed_mps: f64, duration_s: f64, dt_s: f64) -> (Gait, Trace) {
    let mut body = body_at(0.0, 0.0, 0.0, speed_mps, 0.0);
    let mut gait = Gait::new(params, &body, 3).unwrap();
    let mut trace = Vec::new();
    let steps = (duration_s / dt_s).round() as usize;
    for k in 1..=steps {
        let t = k as f64 * dt_s;
        body.position = Point2::new(speed_mps * t, 0.0);
        gait.step(dt_s, &body).unwrap();
        let l = gait.legs();
        trace.push((t, l.left, l.right, gait.phases()));
    }
    (gait, trace)
}

#[test]
fn constant_speed_mean_leg_velocity_equals_body_speed() {
    let v = 1.2;
    let (_, trace) = walk_straight(GaitParams::default(), v, 12.0, 0.01);
    let steady: Vec<_> = trace.iter().filter(|s| s.0 >= 3.0).collect();
    // Least-squares slope of the legs' mean x over time.
    let n = steady.len() as f64;
    let (st, sx) = steady.iter().fold((0.0, 0.0), |(a, b), s| (a + s.0, b + (s.1.x + s.2.x) / 2.0));
    let (mt, mx) = (st / n, sx / n);
    let (num, den) = steady.iter().fold((0.0, 0.0), |(a, b), s| {
        let dt = s.0 - mt;
        (a + dt * ((s.1.x + s.2.x) / 2.0 - mx), b + dt * dt)
    });
    let slope = num / den;
    assert!((slope - v).abs() < 0.01 * v, "mean leg speed {slope} vs body {v}");
    // The feet are centred on the body: mean forward offset within 2 cm, lateral ± w/2.
    let mean_offset = steady.iter().map(|s| (s.1.x + s.2.x) / 2.0 - v * s.0).sum::<f64>() / n;
    assert!(mean_offset.abs() < 0.02, "mean forward offset {mean_offset}");
    let mean_left_y = steady.iter().map(|s| s.1.y).sum::<f64>() / n;
    assert!((mean_left_y - 0.1).abs() < 1e-9);
}

#[test]
fn stance_still_double_support_and_cadence() {
    let params = GaitParams::default();
    let v = 1.3;
    let (gait, trace) = walk_straight(params, v, 12.0, 0.01);
    let mut double_support = 0usize;
    let mut lift_offs = 0usize;
    let mut counted = 0usize;
    for w in trace.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(
            !(b.3[0] == FootPhase::Swing && b.3[1] == FootPhase::Swing),
            "both feet in the air at {} s",
            b.0
        );
        assert!(b.1.dist(b.2) > 2.0 * params.leg_radius_m, "legs overlap at {} s", b.0);
        if a.0 < 3.0 {
            continue;
        }
        counted += 1;
        for (side, (pa, pb)) in [(a.1, b.1), (a.2, b.2)].into_iter().enumerate() {
            if a.3[side] == FootPhase::Stance && b.3[side] == FootPhase::Stance {
                assert_eq!(pa, pb, "stance foot {side} moved at {} s", b.0);
            }
            if a.3[side] == FootPhase::Stance && b.3[side] == FootPhase::Swing {
                lift_offs += 1;
            }
        }
        if b.3 == [FootPhase::Stance, FootPhase::Stance] {
            double_support += 1;
        }
    }
    // Two double-support periods of (0.6 - 0.5) of a stride each.
    let ds = double_support as f64 / counted as f64;
    assert!((ds - 0.2).abs() < 0.02, "double support fraction {ds}");
    let expected_hz = params.cadence_spm(v) / 60.0;
    let measured_hz = lift_offs as f64 / (counted as f64 * 0.01);
    assert!(
        (measured_hz - expected_hz).abs() < 0.03 * expected_hz,
        "{measured_hz} vs {expected_hz}"
    );
    assert!(gait.is_walking());
}

#[test]
fn swing_is_smooth() {
    let v = 1.5;
    let params = GaitParams::default();
    let dt = 0.005;
    let (_, trace) = walk_straight(params, v, 6.0, dt);
    // Minimum jerk peaks at 15/8 of the mean swing speed v / (1 - β).
    let peak = 15.0 / 8.0 * v / (1.0 - params.stance_fraction);
    let mut max_speed: f64 = 0.0;
    let mut max_accel: f64 = 0.0;
    for w in trace.windows(3).filter(|w| w[0].0 > 2.0) {
        let v1 = (w[1].1 - w[0].1) * (1.0 / dt);
        let v2 = (w[2].1 - w[1].1) * (1.0 / dt);
        max_speed = max_speed.max(v2.norm());
        max_accel = max_accel.max((v2 - v1).norm() / dt);
    }
    assert!(max_speed < 1.1 * peak, "foot speed {max_speed} > {peak}");
    // Minimum-jerk acceleration peaks at 10/√3 · D / T² ≈ 5.77 D / T².
    let stride = 2.0 * params.step_length_m(v);
    let swing_s = (1.0 - params.stance_fraction) * 120.0 / params.cadence_spm(v);
    let accel_peak = 10.0 / 3f64.sqrt() * stride / (swing_s * swing_s);
    assert!(max_accel < 1.2 * accel_peak, "foot acceleration {max_accel} > {accel_peak}");
}

#[test]
fn standing_feet_planted_with_sway() {
    let body = body_at(1.0, 2.0, 0.3, 0.0, 0.0);
    let params = GaitParams::default();
    let mut gait = Gait::new(params, &body, 9).unwrap();
    let spot = body.position + Point2::new(-0.3f64.sin(), 0.3f64.cos()) * 0.1;
    let mut max_dev: f64 = 0.0;
    for _ in 0..2000 {
        gait.step(0.01, &body).unwrap();
        assert_eq!(gait.phases(), [FootPhase::Stance, FootPhase::Stance]);
        max_dev = max_dev.max(gait.legs().left.dist(spot));
    }
    assert_eq!(gait.steps_taken(), 0);
    let a = params.sway_amplitude_m;
    let bound = (a * a + (a + params.weight_shift_m).powi(2)).sqrt();
    assert!(max_dev > 0.25 * params.weight_shift_m, "no weight shift seen ({max_dev} m)");
    assert!(max_dev <= bound + 1e-9, "sway {max_dev} m exceeds {bound} m");
}

#[test]
fn stopping_brings_feet_to_rest_beside_the_body() {
    let params = GaitParams::default();
    let mut body = body_at(0.0, 0.0, 0.0, 1.2, 0.0);
    let mut gait = Gait::new(params, &body, 4).unwrap();
    for k in 1..=300 {
        body.position = Point2::new(1.2 * k as f64 * 0.01, 0.0);
        gait.step(0.01, &body).unwrap();
    }
    body.velocity = Point2::default();
    for _ in 0..300 {
        gait.step(0.01, &body).unwrap();
    }
    assert!(!gait.is_walking());
    assert_eq!(gait.phases(), [FootPhase::Stance, FootPhase::Stance]);
    let legs = gait.legs();
    let tol = params.foot_tolerance_m + 2.0 * params.sway_amplitude_m + params.weight_shift_m;
    assert!(legs.left.dist(body.position + Point2::new(0.0, 0.1)) < tol);
    assert!(legs.right.dist(body.position + Point2::new(0.0, -0.1)) < tol);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn turning_walks_keep_the_invariants(
        seed in 0u64..1000,
        speed in 0.3f64..1.6,
        radius in 0.5f64..4.0,
        heading0 in -3.0f64..3.0,
    ) {
        let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(seed);
        let params = GaitParams::draw(&mut rng);
        let omega = speed / radius;
        let state = |t: f64| {
            let a = heading0 + omega * t;
            let c = Point2::new(-radius * heading0.sin(), radius * heading0.cos());
            let p = c + Point2::new(radius * a.sin(), -radius * a.cos());
            body_at(p.x, p.y, a, speed * a.cos(), speed * a.sin())
        };
        let mut gait = Gait::new(params, &state(0.0), seed).unwrap();
        for k in 1..=600 {
            gait.step(0.01, &state(k as f64 * 0.01)).unwrap();
            prop_assert!(gait.phases() != [FootPhase::Swing, FootPhase::Swing]);
            let l = gait.legs();
            prop_assert!(l.left.dist(l.right) > 2.0 * params.leg_radius_m);
        }
        // The feet follow the body: neither is more than a stride away from it.
        let b = state(6.0);
        let reach = 2.0 * params.step_length_m(speed) + params.lateral_separation_m;
        prop_assert!(gait.legs().left.dist(b.position) < reach);
        prop_assert!(gait.legs().right.dist(b.position) < reach);
    }
}
