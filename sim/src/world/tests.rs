use super::*;
use crate::cast::rapier::RapierCaster;
use crate::cast::{BeamTable, CastHit, Caster};
use crate::lidar::{Lidar, LidarConfig};
use crate::plane::Segment;
use rand::{SeedableRng, rngs::StdRng};

/// A 10 m × 10 m scene: a wall whose face is the line x = 3, a low box, a disc straddling 20 cm,
/// a table top above it, and a partition (polyline).
const SRC: &str = r#"
name = "analytic"
bounds_m = [-5.0, -5.0, 10.0, 10.0]
materials = [
  { name = "paint", reflectivity = 0.8, dropout_base = 0.0 },
  { name = "wood", reflectivity = 0.5, dropout_base = 0.0 },
]
shapes = [
  { type = "box", name = "wall", kind = "wall", material = "paint", z_min_m = 0.0, z_max_m = 2.0, center_m = [3.1, 0.0], size_m = [0.2, 8.0] },
  { type = "box", name = "low_box", kind = "furniture", material = "wood", z_min_m = 0.0, z_max_m = 0.1, center_m = [1.5, -1.0], size_m = [0.4, 0.4] },
  { type = "circle", name = "post", kind = "object", object_id = 9, material = "wood", z_min_m = 0.1, z_max_m = 0.3, center_m = [-2.0, 2.0], radius_m = 0.25 },
  { type = "box", name = "table_top", kind = "furniture", material = "wood", z_min_m = 0.7, z_max_m = 0.75, center_m = [-2.0, -2.0], size_m = [1.0, 1.0] },
  { type = "polyline", name = "screen", kind = "wall", material = "wood", z_min_m = 0.0, z_max_m = 1.5, points_m = [[-4.0, -1.0], [-4.0, 1.0]] },
]
"#;

fn world() -> World {
    World::new(&Scene::from_toml_str(SRC, "analytic.toml").unwrap()).unwrap()
}

fn cast_one(caster: &mut impl Caster, pose: Pose2, angle_rad: f64, max_range_m: f64) -> CastHit {
    let beams = BeamTable::new(angle_rad, 1.0, 1);
    let mut out = Vec::new();
    caster.cast_scan(pose, &beams, max_range_m, &mut out);
    assert_eq!(out.len(), 1);
    out[0]
}

#[test]
fn planar_at_cuts_by_height() {
    let w = world();
    let p = w.planar_at(0.2);
    // wall (4 CCW edges) + screen (1 two-sided segment); low box and table top are not cut.
    assert_eq!(p.segments.len(), 5);
    assert_eq!(p.segments.iter().filter(|s| s.two_sided).count(), 1);
    assert_eq!(p.discs.len(), 1);
    assert_eq!(p.discs[0].label, HitKind::Object { object: 9 });
    // Edges of the wall run counter-clockwise: the outside is to the right of a -> b.
    let wall: Vec<&Segment> = p.segments.iter().filter(|s| !s.two_sided).collect();
    let centre = Point2::new(3.1, 0.0);
    for s in wall {
        assert!((s.b - s.a).cross(centre - s.a) > 0.0, "centre must be left of {s:?}");
    }
    let low = w.planar_at(0.05);
    assert_eq!(low.segments.len(), 4 + 4 + 1);
    assert!(low.discs.is_empty());
    assert_eq!(w.planar_at(0.72).segments.len(), 4 + 4 + 1);
}

#[test]
fn beam_hits_wall_at_exact_distance() {
    let mut w = world();
    let mut c = RapierCaster::new(&mut w, 0.2);
    // Straight ahead: the wall's face is 3 m away.
    let h = cast_one(&mut c, Pose2::IDENTITY, 0.0, 10.0);
    assert!((h.range_m - 3.0).abs() < 1e-5, "{h:?}");
    assert_eq!(h.label, HitKind::Wall);
    assert!((h.incidence_cos - 1.0).abs() < 1e-6);
    // At 30°: 3 / cos 30° = 2√3, incidence cos = cos 30° = √3 / 2.
    let h = cast_one(&mut c, Pose2::IDENTITY, std::f64::consts::FRAC_PI_6, 10.0);
    assert!((h.range_m - 2.0 * 3f64.sqrt()).abs() < 1e-5, "{h:?}");
    assert!((h.incidence_cos as f64 - 3f64.sqrt() / 2.0).abs() < 1e-5);
    // The same beam from a rotated, translated sensor.
    let pose = Pose2::new(1.0, 0.5, 0.25);
    let h = cast_one(&mut c, pose, -0.25, 10.0);
    assert!((h.range_m - 2.0).abs() < 1e-5, "{h:?}");
}

#[test]
fn disc_straddling_the_plane_is_hit_box_below_is_not() {
    let mut w = world();
    let mut c = RapierCaster::new(&mut w, 0.2);
    // The post at (-2, 2), r = 0.25, seen from the origin: √8 - 1/4.
    let h = cast_one(&mut c, Pose2::IDENTITY, 3.0 * std::f64::consts::FRAC_PI_4, 10.0);
    assert!((h.range_m - (8f64.sqrt() - 0.25)).abs() < 1e-5, "{h:?}");
    assert_eq!(h.label, HitKind::Object { object: 9 });
    // The low box at (1.5, -1) is below 20 cm: the beam through it reaches the wall.
    let angle = (-1.0f64).atan2(1.5);
    let h = cast_one(&mut c, Pose2::IDENTITY, angle, 10.0);
    assert_eq!(h.label, HitKind::Wall);
    assert!((h.range_m - 3.0 / angle.cos()).abs() < 1e-5);
    // At 5 cm the box is there: its near face x = 1.3.
    let mut w = world();
    let mut c = RapierCaster::new(&mut w, 0.05);
    let h = cast_one(&mut c, Pose2::IDENTITY, angle, 10.0);
    assert_eq!(h.label, HitKind::Furniture);
    assert!((h.range_m - 1.3 / angle.cos()).abs() < 1e-5);
    // The table top at 0.7 m is invisible at 20 cm, so the beam towards it finds nothing.
    let mut w = world();
    let mut c = RapierCaster::new(&mut w, 0.2);
    let h = cast_one(&mut c, Pose2::IDENTITY, -3.0 * std::f64::consts::FRAC_PI_4, 10.0);
    assert_eq!(h, CastHit::NONE);
}

#[test]
fn beyond_max_range_is_no_hit() {
    let mut w = world();
    let mut c = RapierCaster::new(&mut w, 0.2);
    assert_eq!(cast_one(&mut c, Pose2::IDENTITY, 0.0, 2.99), CastHit::NONE);
    assert!(cast_one(&mut c, Pose2::IDENTITY, 0.0, 3.01).range_m < 3.01);
    // Through the open side of the world: nothing at all.
    assert_eq!(
        cast_one(&mut c, Pose2::IDENTITY, std::f64::consts::FRAC_PI_2, 100.0),
        CastHit::NONE
    );
    // A non-finite pose casts nothing.
    assert_eq!(cast_one(&mut c, Pose2::new(f64::NAN, 0.0, 0.0), 0.0, 10.0), CastHit::NONE);
}

#[test]
fn polyline_is_two_sided() {
    let mut w = world();
    let mut c = RapierCaster::new(&mut w, 0.2);
    let from_east = cast_one(&mut c, Pose2::new(-3.0, 0.0, 0.0), std::f64::consts::PI, 10.0);
    assert!((from_east.range_m - 1.0).abs() < 1e-5);
    let from_west = cast_one(&mut c, Pose2::new(-4.5, 0.0, 0.0), 0.0, 10.0);
    assert!((from_west.range_m - 0.5).abs() < 1e-5);
}

#[test]
fn movers_move_in_rapier_and_in_the_plane() {
    let mut w = world();
    let leg = w.add_disc(HitKind::LeftLeg { person: 4 }, 0.1, 0.0, 0.9, 0).unwrap();
    w.set_mover_pose(leg, Pose2::new(1.0, 0.0, 0.0)).unwrap();
    let h = cast_one(&mut RapierCaster::new(&mut w, 0.2), Pose2::IDENTITY, 0.0, 10.0);
    assert_eq!(h.label, HitKind::LeftLeg { person: 4 });
    assert!((h.range_m - 0.9).abs() < 1e-5, "{h:?}");
    w.set_mover_pose(leg, Pose2::new(1.0, 2.0, 0.0)).unwrap();
    assert!(w.needs_sync());
    let h = cast_one(&mut RapierCaster::new(&mut w, 0.2), Pose2::IDENTITY, 0.0, 10.0);
    assert_eq!(h.label, HitKind::Wall);
    assert_eq!(w.planar_at(0.2).discs.last().unwrap().center, Point2::new(1.0, 2.0));
    // A pallet-like block mover seen only in its own height band.
    let block =
        [(0.0, 0.0), (0.145, 0.0), (0.145, 0.1), (0.0, 0.1)].map(|(x, y)| Point2::new(x, y));
    let id = w.add_polygon(HitKind::Pallet { pallet: 2 }, &block, 0.022, 0.1, 0).unwrap();
    w.set_mover_pose(id, Pose2::new(2.0, -0.05, 0.0)).unwrap();
    assert_eq!(
        w.planar_at(0.05)
            .segments
            .iter()
            .filter(|s| s.label == HitKind::Pallet { pallet: 2 })
            .count(),
        4
    );
    assert!(w.planar_at(0.2).segments.iter().all(|s| s.label != HitKind::Pallet { pallet: 2 }));
    let h = cast_one(&mut RapierCaster::new(&mut w, 0.05), Pose2::IDENTITY, 0.0, 10.0);
    assert_eq!(h.label, HitKind::Pallet { pallet: 2 });
    assert!((h.range_m - 2.0).abs() < 1e-5);
    w.remove_mover(id).unwrap();
    let h = cast_one(&mut RapierCaster::new(&mut w, 0.05), Pose2::IDENTITY, 0.0, 10.0);
    assert_eq!(h.label, HitKind::Wall);
    assert!(matches!(w.remove_mover(id), Err(WorldError::UnknownMover(_))));
}

#[test]
fn bad_movers_are_errors() {
    let mut w = world();
    assert!(w.add_disc(HitKind::Wall, 0.0, 0.0, 1.0, 0).is_err());
    assert!(w.add_disc(HitKind::Wall, f64::NAN, 0.0, 1.0, 0).is_err());
    assert!(w.add_disc(HitKind::Wall, 0.1, 1.0, 0.0, 0).is_err());
    let line = [Point2::new(0.0, 0.0), Point2::new(1.0, 0.0), Point2::new(2.0, 0.0)];
    assert!(w.add_polygon(HitKind::Wall, &line, 0.0, 1.0, 0).is_err());
    let ok = w.add_disc(HitKind::Wall, 0.1, 0.0, 1.0, 0).unwrap();
    assert!(w.set_mover_pose(ok, Pose2::new(f64::INFINITY, 0.0, 0.0)).is_err());
    assert!(w.set_mover_pose(MoverId(99), Pose2::IDENTITY).is_err());
}

#[test]
fn from_planar_mirrors_the_plane() {
    let w = world();
    let plane = w.planar_at(0.2);
    let mut copy = World::from_planar(&plane).unwrap();
    assert_eq!(copy.planar_at(0.2), plane);
    let h = cast_one(&mut RapierCaster::new(&mut copy, 123.0), Pose2::IDENTITY, 0.0, 10.0);
    assert!((h.range_m - 3.0).abs() < 1e-5);
}

/// A URG scan from every robot mount of every builtin scene: ranges are plausible.
#[test]
fn builtin_scenes_give_plausible_scans() {
    for name in Scene::builtin_names() {
        let scene = Scene::builtin(name).unwrap();
        let mut world = World::new(&scene).unwrap();
        let mount = scene.sensor_mount("front_laser").expect("every scene has a front_laser");
        let lidar = Lidar::new(LidarConfig::urg_04lx()).unwrap().with_materials(world.materials());
        let mut caster = RapierCaster::new(&mut world, mount.height_m);
        for robot in &scene.robot_mounts {
            let sensor = robot.pose_in_world.compose(&mount.pose_in_base);
            let mut rng = StdRng::seed_from_u64(1);
            let (scan, truth) = lidar.scan(&mut caster, sensor, 0.0, &mut rng);
            let what = format!("{name}/{}", robot.name);
            let hits: Vec<f32> =
                truth.beams.iter().map(|b| b.range_m).filter(|r| r.is_finite()).collect();
            assert!(hits.len() * 10 > 682 * 3, "{what}: only {} hits", hits.len());
            let nearest = hits.iter().copied().fold(f32::INFINITY, f32::min);
            assert!(nearest > 0.1, "{what}: robot stands in something ({nearest} m)");
            assert!(scan.ranges.iter().all(|r| !(r.is_finite() && (*r < 0.02 || *r > 5.6))));
            assert!(truth.beams.iter().any(|b| b.hit == HitKind::Wall), "{what}");
            if *name == "leon_home_apartment" {
                assert!(hits.len() * 10 > 682 * 9, "{what}: the apartment is closed");
                assert!(truth.beams.iter().any(|b| b.hit == HitKind::Furniture), "{what}");
            }
        }
    }
}
