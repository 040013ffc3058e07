//! Hand-computed cases, run through both the reference and the fast caster.

use crate::scenes::{disc, edge, polygon, polyline, rect};
use scanbench_sim::cast::fast::FastCaster;
use scanbench_sim::cast::reference::ReferenceCaster;
use scanbench_sim::cast::{BeamTable, CastHit, Caster};
use scanbench_sim::plane::{PlanarScene, Segment};
use scanbench_types::{HitKind, Point2, Pose2};

const OBJ: HitKind = HitKind::Object { object: 7 };

fn p(x: f64, y: f64) -> Point2 {
    Point2::new(x, y)
}

fn scene(segments: Vec<Segment>, discs: Vec<scanbench_sim::plane::Disc>) -> PlanarScene {
    PlanarScene { segments, discs }
}

/// Casts with both casters; returns `[reference, fast]`.
fn both(
    scene: &PlanarScene,
    pose: Pose2,
    beams: &BeamTable,
    max_range_m: f64,
) -> [Vec<CastHit>; 2] {
    let mut out = [Vec::new(), Vec::new()];
    ReferenceCaster::new(scene).cast_scan(pose, beams, max_range_m, &mut out[0]);
    FastCaster::with_scene(scene).cast_scan(pose, beams, max_range_m, &mut out[1]);
    out
}

#[test]
fn wall_three_metres_ahead() {
    // Beams at -1/2, -1/4, 0, 1/4, 1/2 rad against the wall x = 3: range 3 / cos(angle).
    let wall = scene(rect(p(3.5, 0.0), 0.5, 4.0, 0.0, OBJ), vec![]);
    let beams = BeamTable::new(-0.5, 0.25, 5);
    for hits in both(&wall, Pose2::IDENTITY, &beams, 10.0) {
        assert_eq!(hits[2].range_m, 3.0);
        assert_eq!(hits[2].incidence_cos, 1.0);
        for (i, h) in hits.iter().enumerate() {
            let angle = beams.angles_rad()[i];
            assert!((h.range_m - 3.0 / angle.cos()).abs() < 1e-12, "beam {i}: {h:?}");
            assert!((h.incidence_cos - angle.cos() as f32).abs() < 1e-6);
            assert_eq!((h.label, h.material), (OBJ, 1));
        }
    }
}

#[test]
fn rotated_and_translated_sensor() {
    // Sensor at (1, 2) facing +y (yaw π/2): the wall y = 5 is 3 m ahead.
    let wall = scene(vec![edge(p(-10.0, 5.0), p(10.0, 5.0), OBJ)], vec![]);
    let pose = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
    let beams = BeamTable::new(0.0, 0.1, 1);
    for hits in both(&wall, pose, &beams, 10.0) {
        assert!((hits[0].range_m - 3.0).abs() < 1e-12, "{hits:?}");
    }
}

#[test]
fn back_face_is_invisible_from_outside_and_visible_from_inside() {
    // One-sided edges of a closed CCW outline, seen from inside and from outside.
    let room =
        scene(polygon(&[p(-2.0, -1.0), p(2.0, -1.0), p(2.0, 1.0), p(-2.0, 1.0)], OBJ), vec![]);
    let beams = BeamTable::new(-std::f64::consts::PI, std::f64::consts::FRAC_PI_2, 4);
    // Inside: each beam reaches the wall it points at (from the inside).
    for hits in both(&room, Pose2::IDENTITY, &beams, 10.0) {
        let ranges: Vec<f64> = hits.iter().map(|h| h.range_m).collect();
        for (r, want) in ranges.iter().zip([2.0, 1.0, 2.0, 1.0]) {
            assert!((r - want).abs() < 1e-12, "{ranges:?}");
        }
    }
    // Outside, looking at it from x = -5: the near face at 3, never the far face at 7.
    for hits in both(&room, Pose2::new(-5.0, 0.0, 0.0), &BeamTable::new(0.0, 0.1, 1), 10.0) {
        assert!((hits[0].range_m - 3.0).abs() < 1e-12);
    }
}

#[test]
fn disc_head_on_tangent_and_inside() {
    let beams = BeamTable::new(0.0, 1.0, 1);
    // Head on: centre 2 m ahead, radius 1/4 -> 7/4, incidence 1.
    let head_on = scene(vec![], vec![disc(p(2.0, 0.0), 0.25, OBJ)]);
    for hits in both(&head_on, Pose2::IDENTITY, &beams, 10.0) {
        assert_eq!(hits[0].range_m, 1.75);
        assert_eq!(hits[0].incidence_cos, 1.0);
    }
    // Tangent: centre (3, 1), radius 1, beam along +x touches at (3, 0): range 3, grazing.
    let tangent = scene(vec![], vec![disc(p(3.0, 1.0), 1.0, OBJ)]);
    for hits in both(&tangent, Pose2::IDENTITY, &beams, 10.0) {
        assert_eq!(hits[0].range_m, 3.0);
        assert_eq!(hits[0].incidence_cos, 0.0);
    }
    // Just past the tangent (1 mrad below it): nothing.
    for hits in both(&tangent, Pose2::IDENTITY, &BeamTable::new(-1e-3, 1.0, 1), 10.0) {
        assert_eq!(hits[0], CastHit::NONE);
    }
    // Inside a disc of radius 1 centred 1/2 m behind the sensor: the far crossing, 1/2 m.
    let around = scene(vec![], vec![disc(p(-0.5, 0.0), 1.0, OBJ)]);
    for hits in both(&around, Pose2::IDENTITY, &beams, 10.0) {
        assert!((hits[0].range_m - 0.5).abs() < 1e-12, "{hits:?}");
    }
}

#[test]
fn max_range_gives_infinity_and_is_inclusive() {
    let beams = BeamTable::new(0.0, 1.0, 1);
    let wall_at = |x: f64| scene(vec![edge(p(x, 1.0), p(x, -1.0), OBJ)], vec![]);
    for hits in both(&PlanarScene::default(), Pose2::IDENTITY, &beams, 5.0) {
        assert_eq!(hits[0], CastHit::NONE);
        assert_eq!(hits[0].range_m, f64::INFINITY);
    }
    for hits in both(&wall_at(5.0), Pose2::IDENTITY, &beams, 5.0) {
        assert_eq!(hits[0].range_m, 5.0);
    }
    for hits in both(&wall_at(5.0 + 1e-6), Pose2::IDENTITY, &beams, 5.0) {
        assert_eq!(hits[0], CastHit::NONE);
    }
    let far_disc = scene(vec![], vec![disc(p(5.3, 0.0), 0.25, OBJ)]);
    for hits in both(&far_disc, Pose2::IDENTITY, &beams, 5.0) {
        assert_eq!(hits[0], CastHit::NONE);
    }
    for hits in both(&far_disc, Pose2::IDENTITY, &beams, f64::INFINITY) {
        assert!((hits[0].range_m - 5.05).abs() < 1e-12);
    }
}

#[test]
fn nearest_of_several_and_two_sided_polylines() {
    let beams = BeamTable::new(0.0, 1.0, 1);
    let mut segments = polyline(&[p(4.0, -1.0), p(4.0, 1.0)], HitKind::Wall);
    segments.extend(rect(p(2.5, 0.0), 0.5, 0.5, 0.3, OBJ));
    let s = scene(segments, vec![disc(p(1.5, 0.0), 0.1, HitKind::LeftLeg { person: 1 })]);
    for hits in both(&s, Pose2::IDENTITY, &beams, 10.0) {
        assert!((hits[0].range_m - 1.4).abs() < 1e-12);
        assert_eq!(hits[0].label, HitKind::LeftLeg { person: 1 });
    }
    // The polyline from behind (two-sided): sensor at x = 6 looking back, range 2.
    let back = BeamTable::new(std::f64::consts::PI, 1.0, 1);
    for hits in both(&s, Pose2::new(6.0, 0.0, 0.0), &back, 10.0) {
        assert!((hits[0].range_m - 2.0).abs() < 1e-12);
        assert_eq!(hits[0].label, HitKind::Wall);
    }
}

#[test]
fn no_beam_slips_through_shared_corners() {
    // A closed 97-gon around the sensor whose vertices lie (up to rounding) on beam directions:
    // every beam must hit it, in particular the ones through a vertex.
    let beams = BeamTable::new(-std::f64::consts::PI, std::f64::consts::TAU / 970.0, 970);
    let pose = Pose2::new(0.3, -0.2, 0.0);
    let verts: Vec<Point2> = (0..97)
        .map(|k| {
            let i = k * 10;
            let r = 2.0 + 0.5 * ((k * 7) % 5) as f64;
            pose.translation() + Point2::new(beams.cos()[i], beams.sin()[i]) * r
        })
        .collect();
    let s = scene(polygon(&verts, OBJ), vec![]);
    for hits in both(&s, pose, &beams, 10.0) {
        let misses = hits.iter().filter(|h| !h.range_m.is_finite()).count();
        assert_eq!(misses, 0);
    }
    // From outside: a zig-zag front chain on beams 100, 110, .., 300 (clockwise as the sensor
    // sees it, so the outline is CCW), closed 8 m out. Every beam strictly inside is a hit.
    let on_beam =
        |i: usize, r: f64| pose.translation() + Point2::new(beams.cos()[i], beams.sin()[i]) * r;
    let mut outline: Vec<Point2> =
        (0..=20).rev().map(|k| on_beam(100 + 10 * k, 3.0 + 0.5 * (k % 3) as f64)).collect();
    outline.extend([on_beam(100, 8.0), on_beam(300, 8.0)]);
    let s = scene(polygon(&outline, OBJ), vec![]);
    for hits in both(&s, pose, &beams, 10.0) {
        assert!(hits[101..300].iter().all(|h| h.range_m < 4.5), "a beam slipped through");
        assert!(hits[..99].iter().chain(&hits[302..]).all(|h| h.range_m.is_infinite()));
    }
}

#[test]
fn degenerate_input_never_panics() {
    let beams = BeamTable::new(-1.0, 0.5, 5);
    let nan = f64::NAN;
    let mut segments = vec![
        edge(p(2.0, 0.0), p(2.0, 0.0), OBJ),
        edge(p(nan, 0.0), p(2.0, 1.0), OBJ),
        edge(p(f64::INFINITY, 0.0), p(2.0, 1.0), OBJ),
    ];
    segments.extend(polyline(&[p(1.0, -5.0), p(1.0, 5.0)], HitKind::Wall));
    let discs = vec![
        disc(p(0.5, 0.0), 0.0, OBJ),
        disc(p(nan, 0.0), 0.1, OBJ),
        disc(p(0.5, 0.0), -1.0, OBJ),
    ];
    let s = scene(segments, discs);
    // Degenerate primitives are never hit: the valid wall at x = 1 is.
    for hits in both(&s, Pose2::IDENTITY, &beams, 10.0) {
        assert!(hits.iter().all(|h| h.label == HitKind::Wall), "{hits:?}");
    }
    let bad_poses =
        [Pose2::new(nan, 0.0, 0.0), Pose2::new(0.0, 0.0, nan), Pose2::new(0.0, f64::INFINITY, 0.0)];
    for pose in bad_poses {
        for hits in both(&s, pose, &beams, 10.0) {
            assert_eq!(hits, vec![CastHit::NONE; 5]);
        }
    }
    for max_range_m in [nan, 0.0, -1.0] {
        for hits in both(&s, Pose2::IDENTITY, &beams, max_range_m) {
            assert_eq!(hits, vec![CastHit::NONE; 5]);
        }
    }
    for hits in both(&s, Pose2::IDENTITY, &BeamTable::new(0.0, 0.1, 0), 10.0) {
        assert!(hits.is_empty());
    }
    // A table with NaN directions: those beams report nothing.
    let regular = BeamTable::new(-1.0, 0.5, 5);
    let mut cos = regular.cos().to_vec();
    cos[1] = nan;
    let odd = BeamTable::from_parts(regular.angles_rad().to_vec(), cos, regular.sin().to_vec());
    for hits in both(&s, Pose2::IDENTITY, &odd, 10.0) {
        assert_eq!(hits[1], CastHit::NONE);
        assert_eq!(hits[0].label, HitKind::Wall);
    }
}

#[test]
fn fast_caster_reuses_state_across_scenes_and_tables() {
    let mut fast = FastCaster::new();
    let mut out = Vec::new();
    let near = scene(vec![], vec![disc(p(2.0, 0.0), 0.5, OBJ)]);
    let beams = BeamTable::new(0.0, 1.0, 1);
    fast.set_scene(&near);
    fast.cast_scan(Pose2::IDENTITY, &beams, 10.0, &mut out);
    assert_eq!(out[0].range_m, 1.5);
    // Only the disc moves.
    fast.set_discs(&[disc(p(3.0, 0.0), 0.5, OBJ)]);
    fast.cast_scan(Pose2::IDENTITY, &beams, 10.0, &mut out);
    assert_eq!(out[0].range_m, 2.5);
    // A different table of the same length.
    fast.cast_scan(Pose2::IDENTITY, &BeamTable::new(std::f64::consts::PI, 1.0, 1), 10.0, &mut out);
    assert_eq!(out[0], CastHit::NONE);
    // Segments replaced.
    fast.set_scene(&scene(vec![edge(p(1.0, 1.0), p(1.0, -1.0), OBJ)], vec![]));
    fast.cast_scan(Pose2::IDENTITY, &beams, 10.0, &mut out);
    assert_eq!(out[0].range_m, 1.0);
}
