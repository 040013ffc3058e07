use super::*;

fn bx(x_min: f64, y_min: f64, x_max: f64, y_max: f64) -> PixelBox {
    PixelBox { x_min, y_min, x_max, y_max }
}

#[test]
fn iou_without_plus_one() {
    assert_eq!(bx(0.0, 0.0, 10.0, 10.0).iou(&bx(5.0, 0.0, 15.0, 10.0)), 50.0 / 150.0);
    assert_eq!(bx(0.0, 0.0, 1.0, 1.0).area(), 1.0);
    assert_eq!(bx(0.0, 0.0, 1.0, 1.0).iou(&bx(0.0, 0.0, 1.0, 1.0)), 1.0);
    assert_eq!(bx(0.0, 0.0, 1.0, 1.0).iou(&bx(2.0, 2.0, 3.0, 3.0)), 0.0);
    assert_eq!(bx(1.0, 1.0, 1.0, 1.0).iou(&bx(1.0, 1.0, 1.0, 1.0)), 0.0);
}

#[test]
fn box_ap_by_hand() {
    let a = bx(0.0, 0.0, 10.0, 10.0);
    let det = |b, score| ScoredBox { bbox: b, score };
    let images = vec![
        PalletImage { truth: vec![a], detections: vec![det(a, 0.9), det(a, 0.8)] },
        PalletImage {
            truth: vec![a],
            detections: vec![
                det(bx(5.0, 0.0, 15.0, 10.0), 0.7),
                det(bx(1.0, 0.0, 11.0, 10.0), 0.6),
            ],
        },
    ];
    let r = box_ap(&images, 0.5).unwrap();
    // TP, FP (duplicate), FP (IoU 1/3), TP (IoU 90/110): (1/2, 1) (1/2, 1/2) (1/2, 1/3) (1, 1/2).
    assert_eq!((r.num_gt, r.num_detections), (2, 4));
    assert_eq!(r.ap, Some(1.0 / 2.0 + 0.5 * (1.0 / 3.0 + 1.0 / 2.0) / 2.0));
    assert_eq!(r.ap_11_point, Some((6.0 * 1.0 + 5.0 * 0.5) / 11.0));
    // IoU exactly 0.5 counts.
    let half =
        vec![PalletImage { truth: vec![a], detections: vec![det(bx(0.0, 0.0, 10.0, 5.0), 0.5)] }];
    assert_eq!(box_ap(&half, 0.5).unwrap().ap, Some(1.0));
    // Degenerate inputs.
    assert_eq!(box_ap(&[], 0.5).unwrap().ap, None);
    let bad = vec![PalletImage { truth: vec![bx(2.0, 0.0, 1.0, 1.0)], detections: vec![] }];
    assert!(matches!(box_ap(&bad, 0.5), Err(ScoreError::InvalidInput { .. })));
    assert!(box_ap(&images, 0.0).is_err());
}

#[test]
fn yaw_error_wraps_and_folds_the_half_turn() {
    let truth = Pose2::new(0.0, 0.0, 0.0);
    let e = |yaw: f64, sym| pose_error(&Pose2::new(0.3, 0.4, yaw), &truth, sym);
    assert_eq!(e(PI, PalletSymmetry::HalfTurn).yaw_rad, 0.0);
    assert_eq!(e(PI, PalletSymmetry::None).yaw_rad, PI);
    assert!((e(0.75 * PI, PalletSymmetry::HalfTurn).yaw_deg() - 45.0).abs() < 1e-9);
    assert!((e(0.75 * PI, PalletSymmetry::None).yaw_deg() - 135.0).abs() < 1e-9);
    assert!((e(0.0, PalletSymmetry::None).position_m - 0.5).abs() < 1e-12);
    // 179° against -179° is 2°, not 358°.
    let a = pose_error(
        &Pose2::new(0.0, 0.0, (-179.0f64).to_radians()),
        &Pose2::new(0.0, 0.0, 179.0f64.to_radians()),
        PalletSymmetry::None,
    );
    assert!((a.yaw_deg() - 2.0).abs() < 1e-9);
}

#[test]
fn pose_errors_match_one_to_one() {
    let truth = [Pose2::new(0.0, 0.0, 0.0), Pose2::new(5.0, 0.0, 0.0), Pose2::new(20.0, 0.0, 0.0)];
    let est = [
        Pose2::new(5.4, 0.0, PI + 0.1), // truth 1, 0.4 m; 0.1 rad after the half-turn fold
        Pose2::new(0.3, 0.0, 0.0),      // truth 0, 0.3 m
        Pose2::new(-9.0, 0.0, 0.0),     // nothing within the gate
    ];
    let s = pose_errors(&est, &truth, 1.0, PalletSymmetry::HalfTurn).unwrap();
    let pairs: Vec<(usize, usize)> = s.matched.iter().map(|m| (m.0, m.1)).collect();
    assert_eq!(pairs, vec![(0, 1), (1, 0)]);
    assert_eq!((s.missed, s.spurious), (1, 1));
    assert!((s.mean_position_m.unwrap() - 0.35).abs() < 1e-12);
    assert!((s.rmse_position_m.unwrap() - (0.25f64 / 2.0).sqrt()).abs() < 1e-12);
    assert!((s.max_yaw_deg.unwrap() - 0.1f64.to_degrees()).abs() < 1e-9);
    let none = pose_errors(&[], &truth, 1.0, PalletSymmetry::HalfTurn).unwrap();
    assert_eq!((none.missed, none.mean_position_m), (3, None));
    assert!(
        pose_errors(&[Pose2::new(f64::NAN, 0.0, 0.0)], &truth, 1.0, PalletSymmetry::None).is_err()
    );
}
