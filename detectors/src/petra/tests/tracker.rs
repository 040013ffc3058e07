use super::super::{Association, PetraError, Tracker, TrackerConfig};
use scanbench_types::Detection;

fn det(x: f64, y: f64) -> Detection {
    Detection { x_m: x, y_m: y, score: 0.9 }
}

#[test]
fn a_person_walking_straight_keeps_one_id_and_its_velocity_is_estimated() {
    let mut tr = Tracker::new(TrackerConfig::default()).unwrap();
    // 1.2 m/s along y, 10 Hz, with a ±2 cm zig-zag.
    let mut last = Vec::new();
    for k in 0..60 {
        let t = 0.1 * k as f64;
        let wiggle = if k % 2 == 0 { 0.02 } else { -0.02 };
        last = tr.update(t, &[det(2.0 + wiggle, -3.0 + 1.2 * t)], &[]).unwrap();
        assert_eq!(last.len(), 1);
        assert_eq!(last[0].id, 0, "frame {k}");
    }
    assert!((last[0].vy_mps - 1.2).abs() < 0.1 && last[0].vx_mps.abs() < 0.1, "{:?}", last[0]);
    assert_eq!(tr.live_tracks().len(), 1);
}

#[test]
fn two_people_crossing_keep_their_ids() {
    for association in [Association::ClosestFirst, Association::DetectionOrder] {
        let cfg = TrackerConfig { association, ..TrackerConfig::default() };
        let mut tr = Tracker::new(cfg).unwrap();
        // A walks +x along y = 0, B walks -y along x = 2; their paths cross at (2, 0) at
        // t = 2 s, where they are 0.1 m apart at the closest (B lags by 0.1 m).
        for k in 0..=40 {
            let t = 0.1 * k as f64;
            let a = det(t, 0.0);
            let b = det(2.0, 2.1 - t);
            // Feed them in alternating order so input order cannot carry the ids.
            let people = if k % 2 == 0 { vec![a, b] } else { vec![b, a] };
            let tracks = tr.update(t, &people, &[]).unwrap();
            assert_eq!(tracks.len(), 2, "{association:?} frame {k}");
            let id_of = |x: f64, y: f64| {
                tracks.iter().min_by(|p, q| {
                    let dp = (p.x_m - x).hypot(p.y_m - y);
                    let dq = (q.x_m - x).hypot(q.y_m - y);
                    dp.total_cmp(&dq)
                })
            };
            assert_eq!(id_of(a.x_m, a.y_m).unwrap().id, 0, "{association:?} frame {k}");
            assert_eq!(id_of(b.x_m, b.y_m).unwrap().id, 1, "{association:?} frame {k}");
        }
    }
}

#[test]
fn a_track_unseen_for_longer_than_the_timeout_is_dropped() {
    let cfg = TrackerConfig { timeout_s: 30.0, ..TrackerConfig::default() };
    let mut tr = Tracker::new(cfg).unwrap();
    tr.update(0.0, &[det(1.0, 1.0)], &[]).unwrap();
    assert!(tr.update(30.0, &[], &[]).unwrap().is_empty());
    assert_eq!(tr.live_tracks().len(), 1, "30 s is not yet longer than the timeout");
    tr.update(30.1, &[], &[]).unwrap();
    assert!(tr.live_tracks().is_empty());
    // A person appearing at the old place now gets a new id.
    let t = tr.update(30.2, &[det(1.0, 1.0)], &[]).unwrap();
    assert_eq!(t[0].id, 1);
}

#[test]
fn an_unpaired_leg_keeps_a_track_but_never_starts_one() {
    let mut tr = Tracker::new(TrackerConfig::default()).unwrap();
    assert!(tr.update(0.0, &[], &[det(1.0, 0.0)]).unwrap().is_empty());
    tr.update(0.1, &[det(1.0, 0.0)], &[]).unwrap();
    let t = tr.update(0.2, &[], &[det(1.05, 0.1)]).unwrap();
    assert_eq!(t.len(), 1);
    assert_eq!(t[0].id, 0);
    let off = TrackerConfig { use_unpaired_legs: false, ..TrackerConfig::default() };
    let mut tr = Tracker::new(off).unwrap();
    tr.update(0.1, &[det(1.0, 0.0)], &[]).unwrap();
    assert!(tr.update(0.2, &[], &[det(1.05, 0.1)]).unwrap().is_empty());
}

#[test]
fn a_detection_outside_the_gate_starts_a_new_track() {
    let mut tr = Tracker::new(TrackerConfig::default()).unwrap();
    tr.update(0.0, &[det(1.0, 0.0)], &[]).unwrap();
    let t = tr.update(0.1, &[det(1.6, 0.0)], &[]).unwrap();
    assert_eq!(t.len(), 1);
    assert_eq!(t[0].id, 1);
    assert_eq!(tr.live_tracks().len(), 2);
}

#[test]
fn bad_input_is_an_error() {
    let mut tr = Tracker::new(TrackerConfig::default()).unwrap();
    tr.update(1.0, &[], &[]).unwrap();
    assert!(matches!(tr.update(0.5, &[], &[]), Err(PetraError::BadStamp { .. })));
    assert!(tr.update(f64::NAN, &[], &[]).is_err());
    assert!(matches!(
        tr.update(2.0, &[det(f64::INFINITY, 0.0)], &[]),
        Err(PetraError::NonFiniteDetection { index: 0, .. })
    ));
    let bad = TrackerConfig { measurement_sigma_m: 0.0, ..TrackerConfig::default() };
    assert!(Tracker::new(bad).is_err());
}
