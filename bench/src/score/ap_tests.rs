use super::*;
use scanbench_types::{BeamTruth, HitKind};

fn person(id: u32, x: f64, beams: usize) -> PersonTruth {
    PersonTruth { person: id, position: Point2::new(x, 0.0), leg_beams: beams }
}

fn det(x: f64, score: f32) -> Detection {
    Detection { x_m: x, y_m: 0.0, score }
}

fn at(results: &[ApResult], radius_m: f64) -> &ApResult {
    results.iter().find(|r| r.radius_m == radius_m).unwrap()
}

#[test]
fn visibility_counts_leg_beams() {
    let beam = |hit| BeamTruth { range_m: 1.0, hit };
    let truth = ScanTruth {
        beams: vec![
            beam(HitKind::LeftLeg { person: 1 }),
            beam(HitKind::RightLeg { person: 1 }),
            beam(HitKind::Wall),
            beam(HitKind::LeftLeg { person: 2 }),
        ],
    };
    let people = people_with_visibility(
        &[(1, Point2::new(1.0, 0.0)), (2, Point2::new(2.0, 0.0)), (3, Point2::new(3.0, 0.0))],
        &truth,
    );
    let beams: Vec<usize> = people.iter().map(|p| p.leg_beams).collect();
    assert_eq!(beams, vec![2, 1, 0]);
}

/// Frame 0: visible A at 0 and B at 2, invisible C at 5; frame 1: A alone, missed.
fn fixture() -> Vec<ApFrame> {
    vec![
        ApFrame {
            people: vec![person(1, 0.0, 10), person(2, 2.0, 10), person(3, 5.0, 1)],
            detections: vec![
                det(0.1, 0.9), // TP on A
                det(0.2, 0.8), // A is taken: FP
                det(5.1, 0.7), // on the invisible C: ignored
                det(2.4, 0.6), // B within 0.5 m but not 0.3 m
            ],
        },
        ApFrame { people: vec![person(1, 0.0, 10)], detections: vec![] },
    ]
}

#[test]
fn drow_ap_by_hand() {
    let res = detection_ap(&fixture(), &ApConfig::default()).unwrap();
    let r03 = at(&res, 0.3);
    assert_eq!((r03.num_visible, r03.num_invisible, r03.num_ignored), (3, 1, 1));
    // Outcomes 0.9 TP, 0.8 FP, 0.6 FP: (R, P) = (1/3, 1), (1/3, 1/2), (1/3, 1/3).
    assert_eq!(r03.ap, Some(1.0 / 3.0));
    assert_eq!(r03.peak_f1, Some(2.0 / (2.0 + 0.0 + 2.0)));
    assert_eq!(r03.peak_f1_threshold, Some(0.9));
    assert_eq!(r03.eer, Some(1.0 / 3.0));
    let r05 = at(&res, 0.5);
    // 0.6 becomes a TP: last point (2/3, 2/3); area 1/3 + (1/3) (1/2 + 2/3) / 2.
    let ap = r05.ap.unwrap();
    assert!((ap - 19.0 / 36.0).abs() < 1e-12, "{ap}");
    assert_eq!(r05.peak_f1, Some(4.0 / (4.0 + 1.0 + 1.0)));
}

#[test]
fn hungarian_beats_greedy_where_it_should() {
    // A at 0, B at 0.5; the higher-scored detection at 0.24 is nearest to A, the other at -0.2.
    let frames = vec![ApFrame {
        people: vec![person(1, 0.0, 9), person(2, 0.5, 9)],
        detections: vec![det(0.24, 0.9), det(-0.2, 0.8)],
    }];
    let cfg = ApConfig { radii_m: vec![0.3], min_visible_beams: 5 };
    // Hungarian: 0.24 -> B, -0.2 -> A: two TP, AP 1.
    assert_eq!(detection_ap(&frames, &cfg).unwrap()[0].ap, Some(1.0));
    // Greedy VOC: 0.24 takes A, -0.2 finds A taken: FP. 11-point: recall 1/2 at precision 1.
    let greedy = detection_ap_11_point_greedy(&frames, &cfg).unwrap();
    assert_eq!(greedy[0].ap, Some(6.0 / 11.0));
    assert!(greedy[0].method.contains("11-point"));
}

#[test]
fn greedy_ignores_invisible_and_matches_fixture() {
    let res = detection_ap_11_point_greedy(&fixture(), &ApConfig::default()).unwrap();
    let r03 = at(&res, 0.3);
    assert_eq!(r03.num_ignored, 1);
    // Same outcomes as Hungarian here: R reaches 1/3 at P = 1 -> t in {0, 0.1, 0.2, 0.3}.
    assert_eq!(r03.ap, Some(4.0 / 11.0));
}

#[test]
fn degenerate_inputs_do_not_panic() {
    let cfg = ApConfig::default();
    let empty = detection_ap(&[], &cfg).unwrap();
    assert_eq!(empty[0].ap, None);
    assert_eq!(empty[0].peak_f1, None);
    let missed = vec![ApFrame { people: vec![person(1, 0.0, 9)], detections: vec![] }];
    assert_eq!(detection_ap(&missed, &cfg).unwrap()[0].ap, Some(0.0));
    assert_eq!(detection_ap_11_point_greedy(&missed, &cfg).unwrap()[0].ap, Some(0.0));
    let nan = vec![ApFrame { people: vec![], detections: vec![det(f64::NAN, 0.5)] }];
    assert!(detection_ap(&nan, &cfg).is_err());
    let bad = ApConfig { radii_m: vec![-1.0], min_visible_beams: 5 };
    assert!(detection_ap(&missed, &bad).is_err());
}
