//! Labellers on hand-built scans: leg discs and a wall in front of a URG-04LX.

use super::*;
use scanbench_detectors::petra::{OccupancyConfig, PersonEstimate};
use scanbench_types::{BeamTruth, HitKind, LaserScan, Point2, ScanTruth};

/// A disc of `radius` at `centre`, belonging to `person`'s leg when `person` is `Some`.
struct Disc {
    centre: Point2,
    radius: f64,
    person: Option<u32>,
}

/// Exact ranges and truth of discs and straight walls `normal · p = offset_m` (682 beams,
/// 2π/1024 apart).
fn scene(discs: &[Disc], walls: &[(Point2, f64)]) -> (LaserScan, ScanTruth) {
    let n = 682;
    let mut scan = LaserScan {
        stamp_s: 0.0,
        frame_id: "laser".into(),
        angle_min: -2.086_214,
        angle_max: -2.086_214 + 0.006_136 * (n - 1) as f32,
        angle_increment: 0.006_136,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.02,
        range_max: 5.6,
        ranges: vec![f32::INFINITY; n],
        intensities: vec![],
    };
    let mut truth =
        ScanTruth { beams: vec![BeamTruth { range_m: f32::INFINITY, hit: HitKind::Nothing }; n] };
    for i in 0..n {
        let a = scan.beam_angle(i);
        let d = Point2::new(a.cos(), a.sin());
        let mut best = (f64::INFINITY, HitKind::Nothing);
        for &(normal, offset_m) in walls {
            let along = normal.dot(d);
            if along > 1e-9 && offset_m / along < best.0 {
                best = (offset_m / along, HitKind::Wall);
            }
        }
        for disc in discs {
            let b = d.dot(disc.centre);
            let q = b * b - (disc.centre.dot(disc.centre) - disc.radius * disc.radius);
            let t = b - q.max(0.0).sqrt();
            if q >= 0.0 && t > 0.0 && t < best.0 {
                let hit =
                    disc.person.map_or(HitKind::Furniture, |person| HitKind::LeftLeg { person });
                best = (t, hit);
            }
        }
        if best.0 <= 5.6 {
            scan.ranges[i] = best.0 as f32;
            truth.beams[i] = BeamTruth { range_m: best.0 as f32, hit: best.1 };
        }
    }
    (scan, truth)
}

fn wall_x(x_m: f64) -> (Point2, f64) {
    (Point2::new(1.0, 0.0), x_m)
}

fn person_discs(person: u32, at: Point2) -> [Disc; 2] {
    [-0.15, 0.15].map(|dy| Disc {
        centre: at + Point2::new(0.0, dy),
        radius: 0.06,
        person: Some(person),
    })
}

fn labelled_points(
    map: &scanbench_detectors::petra::GridMap,
    geo: &OccupancyConfig,
) -> Vec<Point2> {
    let n = map.size_px;
    (0..n * n)
        .filter(|&i| map.cells[i] != 0.0)
        .map(|i| geo.pixel_to_point((i / n) as f64, (i % n) as f64))
        .collect()
}

#[test]
fn exact_labels_are_the_pixels_of_the_leg_beams() {
    let mut discs: Vec<Disc> = person_discs(7, Point2::new(2.0, 0.5)).into();
    discs.push(Disc { centre: Point2::new(1.5, -0.6), radius: 0.03, person: None }); // a table leg
    let (scan, truth) = scene(&discs, &[wall_x(4.0)]);
    for geo in [OccupancyConfig::petra(), OccupancyConfig::petra_compatible()] {
        let map = exact_labels(&scan, &truth, &geo).unwrap();
        let mut expected = scanbench_detectors::petra::GridMap::zeros(256);
        let mut leg_beams = 0;
        for i in truth.beams_on_person(7) {
            leg_beams += 1;
            if let Some((r, c)) = geo.beam_pixel(&scan, i) {
                expected.set(r, c, 1.0);
            }
        }
        assert!(leg_beams > 10);
        assert_eq!(map, expected);
        // Every label pixel is also an input pixel.
        let input = geo.rasterise(&scan).unwrap();
        assert!(map.cells.iter().zip(&input.cells).all(|(l, x)| *l == 0.0 || *x == 1.0));
    }
    let short = ScanTruth { beams: truth.beams[..10].to_vec() };
    assert!(matches!(
        exact_labels(&scan, &short, &OccupancyConfig::petra()),
        Err(LabelError::TruthLength { beams: 682, truth: 10, .. })
    ));
}

#[test]
fn kio_labels_follow_the_tag_and_its_error() {
    let geo = OccupancyConfig::petra();
    let discs = person_discs(1, Point2::new(2.0, 0.0));
    let (scan, truth) = scene(&discs, &[wall_x(4.0)]);
    let cfg = KioConfig::default();
    let exact = exact_labels(&scan, &truth, &geo).unwrap();
    // A perfect tag labels both legs, and nothing else (the wall is 2 m behind).
    let on_target = kio_labels(&scan, &[Point2::new(2.0, 0.0)], &geo, &cfg).unwrap().unwrap();
    assert_eq!(on_target, exact);
    // A tag 0.45 m to the left: only readings within 0.5 m of it, i.e. the left leg.
    let off = kio_labels(&scan, &[Point2::new(2.0, 0.45)], &geo, &cfg).unwrap().unwrap();
    let pts = labelled_points(&off, &geo);
    assert!(!pts.is_empty() && pts.len() < exact.count_nonzero());
    assert!(pts.iter().all(|p| p.y > 0.0 && p.dist(Point2::new(2.0, 0.45)) < 0.52));
    // A tag far from anything: no label pixel, sample dropped.
    assert_eq!(kio_labels(&scan, &[Point2::new(1.0, -1.5)], &geo, &cfg).unwrap(), None);
}

#[test]
fn kio_never_labels_more_than_two_people() {
    let geo = OccupancyConfig::petra();
    let centres = [Point2::new(1.5, -1.0), Point2::new(2.0, 0.0), Point2::new(2.5, 1.0)];
    let discs: Vec<Disc> =
        centres.iter().enumerate().flat_map(|(k, &c)| person_discs(k as u32, c)).collect();
    let (scan, _) = scene(&discs, &[wall_x(4.5)]);
    let cfg = KioConfig::default();
    let map = kio_labels(&scan, &centres[..2], &geo, &cfg).unwrap().unwrap();
    let pts = labelled_points(&map, &geo);
    assert!(pts.iter().all(|p| p.dist(centres[2]) > 0.5), "the untagged person is labelled");
    assert!(
        pts.iter().any(|p| p.dist(centres[0]) < 0.3)
            && pts.iter().any(|p| p.dist(centres[1]) < 0.3)
    );
    assert!(matches!(
        kio_labels(&scan, &centres, &geo, &cfg),
        Err(LabelError::TooManyTags { max: 2, got: 3 })
    ));
    assert!(kio_labels(&scan, &[Point2::new(f64::NAN, 0.0)], &geo, &cfg).is_err());
}

#[test]
fn kio_erases_the_wall_behind_a_person_but_keeps_the_legs() {
    let geo = OccupancyConfig::petra();
    // A person beside a side wall (y = 1.25 m), the tag 0.15 m off towards the wall: the 0.5 m
    // disc around the tag takes in 0.8 m of wall, which the Hough step removes; the legs' lit
    // sides face away from it (at least 0.24 m, 12 px, from it).
    let at = Point2::new(2.0, 0.8);
    let tag = at + Point2::new(0.0, 0.15);
    let (scan, truth) = scene(&person_discs(1, at), &[wall_x(4.0), (Point2::new(0.0, 1.0), 1.25)]);
    let kept = kio_labels(&scan, &[tag], &geo, &KioConfig::default()).unwrap().unwrap();
    let raw =
        kio_labels(&scan, &[tag], &geo, &KioConfig { erase_lines: false, ..KioConfig::default() })
            .unwrap()
            .unwrap();
    let wall_px = |m: &scanbench_detectors::petra::GridMap| {
        labelled_points(m, &geo).iter().filter(|p| p.y > 1.15).count()
    };
    assert!(wall_px(&raw) > 20, "the disc reaches the wall");
    assert_eq!(wall_px(&kept), 0, "wall pixels survive the Hough erasure");
    assert_eq!(kept, exact_labels(&scan, &truth, &geo).unwrap(), "leg pixels were erased");
}

#[test]
fn bootstrap_labels_are_15_cm_discs_around_the_detected_legs() {
    let geo = OccupancyConfig::petra();
    let (scan, _) = scene(&person_discs(1, Point2::new(2.0, 0.0)), &[wall_x(2.2)]);
    let legs = [Point2::new(1.95, 0.15), Point2::new(1.95, -0.15)];
    let person = PersonEstimate { position: Point2::new(1.95, 0.0), legs: Some(legs), score: 0.9 };
    let cfg = BootstrapConfig::default();
    let map = bootstrap_labels(&scan, &[person], &geo, &cfg).unwrap().unwrap();
    let mut expected = scanbench_detectors::petra::GridMap::zeros(256);
    for i in 0..scan.len() {
        if let Some(p) = geo.beam_point(&scan, i)
            && legs.iter().any(|l| p.dist(*l) < 0.15)
        {
            let (r, c) = geo.point_to_pixel(p).unwrap();
            expected.set(r, c, 1.0);
        }
    }
    assert_eq!(map, expected);
    // The wall 0.25 m behind is outside both leg discs; with the legs unknown the 0.30 m disc
    // around the centre reaches it.
    assert!(labelled_points(&map, &geo).iter().all(|p| p.x < 2.1));
    let centre_only = PersonEstimate { legs: None, ..person };
    let wide = bootstrap_labels(&scan, &[centre_only], &geo, &cfg).unwrap().unwrap();
    assert!(wide.count_nonzero() > map.count_nonzero());
    assert!(labelled_points(&wide, &geo).iter().all(|p| p.dist(person.position) < 0.32));
    assert_eq!(bootstrap_labels(&scan, &[], &geo, &cfg).unwrap(), None);
    let bad = PersonEstimate { position: Point2::new(f64::NAN, 0.0), ..person };
    assert!(bootstrap_labels(&scan, &[bad], &geo, &cfg).is_err());
}
