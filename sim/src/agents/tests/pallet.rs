use crate::agents::{EPAL_HEIGHT_M, Pallet, PalletLoad, PalletSpec};
use scanbench_types::{HitKind, Point2, Pose2};

/// Lengths of the segments lying on the line `x = x_m` of the pallet frame (origin at the centre).
fn face_lengths(p: &Pallet, height_m: f64, on: impl Fn(Point2, Point2) -> bool) -> Vec<f64> {
    let mut v: Vec<(f64, f64)> = p
        .segments_at(height_m)
        .unwrap()
        .iter()
        .filter(|s| on(s.a, s.b))
        .map(|s| (s.a.x.min(s.b.x) + s.a.y.min(s.b.y), s.a.dist(s.b)))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v.into_iter().map(|(_, l)| l).collect()
}

fn close(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9)
}

#[test]
fn block_height_shows_nine_blocks_and_the_face_pattern() {
    let p = Pallet::new(4, Pose2::IDENTITY).unwrap();
    let rects = p.rectangles_at(0.05).unwrap();
    assert_eq!(rects.len(), 9);
    assert!(
        p.segments_at(0.05)
            .unwrap()
            .iter()
            .all(|s| s.label == HitKind::Pallet { pallet: 4 } && !s.two_sided)
    );
    // The 800 mm face (x = -0.6): blocks 100 | 145 | 100 mm.
    let short = face_lengths(&p, 0.05, |a, b| (a.x + 0.6).abs() < 1e-9 && (b.x + 0.6).abs() < 1e-9);
    assert!(close(&short, &[0.1, 0.145, 0.1]), "{short:?}");
    // The 1200 mm face (y = -0.4): three 145 mm blocks.
    let long = face_lengths(&p, 0.05, |a, b| (a.y + 0.4).abs() < 1e-9 && (b.y + 0.4).abs() < 1e-9);
    assert!(close(&long, &[0.145, 0.145, 0.145]), "{long:?}");
    // Slots: 227.5 mm between the 800 mm face's blocks, 382.5 mm on the 1200 mm face.
    let mut ys: Vec<f64> =
        rects.iter().filter(|r| (r[0].x + 0.6).abs() < 1e-9).map(|r| r[0].y).collect();
    ys.sort_by(f64::total_cmp);
    assert!(((ys[1] - ys[0]) - (0.1 + 0.2275)).abs() < 1e-9);
    let mut xs: Vec<f64> =
        rects.iter().filter(|r| (r[0].y + 0.4).abs() < 1e-9).map(|r| r[0].x).collect();
    xs.sort_by(f64::total_cmp);
    assert!(((xs[1] - xs[0]) - (0.145 + 0.3825)).abs() < 1e-9);
}

#[test]
fn slices_by_height() {
    let p = Pallet::new(0, Pose2::new(3.0, -1.0, 0.4)).unwrap();
    assert_eq!(p.rectangles_at(0.01).unwrap().len(), 3); // bottom boards
    assert_eq!(p.rectangles_at(0.11).unwrap().len(), 3); // stringer boards
    assert_eq!(p.rectangles_at(0.13).unwrap().len(), 5); // deck boards
    assert!(p.rectangles_at(0.2).unwrap().is_empty()); // an empty pallet: nothing at 20 cm
    assert!(p.rectangles_at(-0.01).unwrap().is_empty());
    assert!(p.segments_at(f64::NAN).is_err());
    // Deck board widths: 145, 100, 145, 100, 145 mm (areas / 1.2 m).
    let mut widths: Vec<f64> =
        p.rectangles_at(0.13).unwrap().iter().map(|r| r[0].dist(r[3])).collect();
    widths.sort_by(f64::total_cmp);
    assert!(close(&widths, &[0.1, 0.1, 0.145, 0.145, 0.145]), "{widths:?}");
}

#[test]
fn rectangles_are_ccw_and_inside_the_footprint() {
    let pose = Pose2::new(1.0, 2.0, 2.2);
    let p = Pallet::new(1, pose).unwrap();
    let fp = p.footprint();
    let area = |r: &[Point2; 4]| (0..4).map(|k| r[k].cross(r[(k + 1) % 4])).sum::<f64>() / 2.0;
    assert!((area(&fp) - 1.2 * 0.8).abs() < 1e-9);
    for h in [0.01, 0.05, 0.11, 0.13] {
        for r in p.rectangles_at(h).unwrap() {
            assert!(area(&r) > 0.0, "not counter-clockwise at {h} m");
            for c in r {
                let local = pose.inverse_transform_point(c);
                assert!(local.x.abs() <= 0.6 + 1e-9 && local.y.abs() <= 0.4 + 1e-9);
            }
        }
    }
}

#[test]
fn load_and_stacking() {
    let load =
        PalletLoad { length_m: 1.0, width_m: 0.6, height_m: 0.5, offset_m: Point2::default() };
    let loaded = Pallet::new(2, Pose2::IDENTITY).unwrap().with_load(load).unwrap();
    let at20 = loaded.rectangles_at(0.2).unwrap();
    assert_eq!(at20.len(), 1);
    assert!((at20[0][0].dist(at20[0][1]) - 1.0).abs() < 1e-12);
    assert!(loaded.rectangles_at(0.7).unwrap().is_empty());
    assert!((loaded.height_m() - (EPAL_HEIGHT_M + 0.5)).abs() < 1e-12);
    let stack = Pallet::new(3, Pose2::IDENTITY).unwrap().stacked(2).unwrap();
    // 0.2 m is 56 mm into the second pallet: its nine blocks.
    assert_eq!(stack.rectangles_at(0.2).unwrap().len(), 9);
    assert!(stack.rectangles_at(0.3).unwrap().is_empty());
    assert!(Pallet::new(0, Pose2::IDENTITY).unwrap().stacked(0).is_err());
    let bad = PalletLoad { height_m: f64::NAN, ..load };
    assert!(Pallet::new(0, Pose2::IDENTITY).unwrap().with_load(bad).is_err());
}

#[test]
fn visible_faces_face_the_viewer() {
    let p = Pallet::new(0, Pose2::IDENTITY).unwrap();
    let viewer = Point2::new(-3.0, 0.0);
    let faces = p.visible_faces_at(0.05, viewer).unwrap();
    // From (-3, 0): every block's -x face, plus the +y faces of the y = -0.4 row and the -y
    // faces of the y = +0.4 row (facing the viewer, though the caster will find them occluded).
    assert!(faces.iter().all(|s| (s.b - s.a).cross(viewer - s.a) < 0.0));
    let front = faces.iter().filter(|s| (s.a.x - s.b.x).abs() < 1e-12).count();
    assert_eq!(front, 9);
    assert_eq!(faces.len(), 9 + 3 + 3);
}

#[test]
fn spec_from_toml_builds_and_reports_truth() {
    let text = "id = 5\nstack_count = 2\n[pose_in_world]\nx_m = 1.0\ny_m = 2.0\nyaw_rad = 0.5\n";
    let spec: PalletSpec = toml::from_str(text).unwrap();
    let pallet = spec.build().unwrap();
    assert_eq!(pallet.stack_count(), 2);
    let truth = pallet.truth();
    assert_eq!(truth.footprint, pallet.footprint());
    assert!((truth.height_m - 2.0 * EPAL_HEIGHT_M).abs() < 1e-12);
    assert!(toml::from_str::<PalletSpec>("id = 1\ncolour = 3\n").is_err());
    let zero = PalletSpec { stack_count: 0, ..spec };
    assert!(zero.build().is_err());
}
