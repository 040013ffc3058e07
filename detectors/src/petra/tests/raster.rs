use super::super::{GridMap, OccupancyConfig, PetraCompat};
use proptest::prelude::*;
use scanbench_types::{LaserScan, Point2};

fn five_beam_scan(ranges: Vec<f32>) -> LaserScan {
    // Beams at -0.5, -0.25, 0, 0.25, 0.5 rad (exact in f32).
    LaserScan { angle_min: -0.5, angle_increment: 0.25, ..super::urg_scan(ranges) }
}

#[test]
fn known_points_land_on_known_pixels() {
    let cfg = OccupancyConfig::petra();
    assert_eq!(cfg.point_to_pixel(Point2::new(1.0, 0.0)), Some((50, 128)));
    assert_eq!(cfg.point_to_pixel(Point2::new(0.51, 0.31)), Some((25, 128 - 15)));
    // y = -0.15 m: floor(-7.5) = -8, so column 136.
    assert_eq!(cfg.point_to_pixel(Point2::new(2.0, -0.15)), Some((100, 136)));
    assert_eq!(cfg.point_to_pixel(Point2::new(0.0, 2.56)), Some((0, 0)));
    assert_eq!(cfg.point_to_pixel(Point2::new(0.0, -2.56)), None);
    assert_eq!(cfg.point_to_pixel(Point2::new(5.12, 0.0)), None);
    assert_eq!(cfg.point_to_pixel(Point2::new(-0.01, 0.0)), None);
    assert_eq!(cfg.point_to_pixel(Point2::new(f64::NAN, 0.0)), None);
    let small = OccupancyConfig::small();
    assert_eq!(small.point_to_pixel(Point2::new(1.0, 0.0)), Some((12, 32)));
}

#[test]
fn beam_index_offset_moves_the_hit_by_one_beam() {
    let scan = five_beam_scan(vec![1.0, 2.0, 3.0, 4.0, 5.0]);
    // Corrected: beam 2 (3 m) is straight ahead. Original: beam 1 (2 m) is, at angle
    // -0.5 + 0.25 (1 + 1) = 0.
    let corrected = OccupancyConfig::petra();
    assert_eq!(corrected.beam_pixel(&scan, 2), Some((150, 128)));
    let original = OccupancyConfig::petra_compatible();
    assert_eq!(original.beam_pixel(&scan, 1), Some((100, 128)));
    // Beam 4 of the original points at 0.75 rad: x = 5 cos 0.75 = 3.658, y = 3.408.
    assert_eq!(original.beam_pixel(&scan, 4), None, "y = 3.41 m is outside the map");
}

#[test]
fn dropped_ranges_by_mode() {
    let scan = five_beam_scan(vec![f32::NAN, f32::INFINITY, 5.13, f32::NEG_INFINITY, 0.01]);
    for cfg in [OccupancyConfig::petra(), OccupancyConfig::petra_compatible()] {
        for i in 0..4 {
            assert_eq!(cfg.beam_point(&scan, i), None, "beam {i}");
        }
    }
    // 1 cm is below range_min (an error code on the URG): only the corrected mode drops it.
    assert_eq!(OccupancyConfig::petra().beam_point(&scan, 4), None);
    assert!(OccupancyConfig::petra_compatible().beam_point(&scan, 4).is_some());
    let map = OccupancyConfig::petra().rasterise(&scan).unwrap();
    assert_eq!(map.count_nonzero(), 0);
}

#[test]
fn rasterise_marks_ones_and_compat_scaling_gives_0_and_255() {
    let scan = five_beam_scan(vec![1.0, 2.0, 3.0, 4.0, 1.5]);
    let cfg = OccupancyConfig::petra_compatible();
    let map = cfg.rasterise(&scan).unwrap();
    assert!(map.cells.iter().all(|&v| v == 0.0 || v == 1.0));
    let k = map.count_nonzero();
    assert!(k >= 3);
    let input = cfg.model_input(&map);
    assert!(input.cells.iter().all(|&v| v == 0.0 || v == 255.0));
    assert_eq!(input.cells.iter().filter(|&&v| v == 255.0).count(), k);
    // Corrected: the 0/1 map itself. Empty map under compat scaling: zeros, not NaN.
    assert_eq!(OccupancyConfig::petra().model_input(&map), map);
    let empty = cfg.model_input(&GridMap::zeros(256));
    assert!(empty.cells.iter().all(|&v| v == 0.0));
}

#[test]
fn inverse_corner_and_centre() {
    let original = OccupancyConfig::petra_compatible();
    let p = original.pixel_to_point(50.0, 128.0);
    assert!((p.x - 1.0).abs() < 1e-12 && p.y.abs() < 1e-12);
    // The phantom of a zero-area contour: pixel (0, 0) is (0, 2.56) m.
    let p = original.pixel_to_point(0.0, 0.0);
    assert!(p.x.abs() < 1e-12 && (p.y - 2.56).abs() < 1e-12);
    let corrected = OccupancyConfig::petra();
    let p = corrected.pixel_to_point(50.0, 128.0);
    assert!((p.x - 1.01).abs() < 1e-12 && (p.y - 0.01).abs() < 1e-12);
}

#[test]
fn bad_configs_and_scans_are_errors() {
    let mut cfg = OccupancyConfig::petra();
    cfg.size_px = 0;
    assert!(cfg.validate().is_err());
    cfg.size_px = 255;
    assert!(cfg.validate().is_err());
    let cfg = OccupancyConfig { resolution_m: f64::NAN, ..OccupancyConfig::petra() };
    assert!(cfg.validate().is_err());
    let scan = LaserScan { angle_increment: f32::NAN, ..five_beam_scan(vec![1.0]) };
    assert!(OccupancyConfig::petra().rasterise(&scan).is_err());
    assert!(GridMap::from_cells(4, vec![0.0; 15]).is_err());
}

proptest! {
    #[test]
    fn centre_inverse_is_within_half_a_pixel(x in 0.0f64..5.1, y in -2.5f64..2.5) {
        let cfg = OccupancyConfig { compat: PetraCompat::corrected(), ..OccupancyConfig::petra() };
        let (r, c) = cfg.point_to_pixel(Point2::new(x, y)).unwrap();
        let q = cfg.pixel_to_point(r as f64, c as f64);
        prop_assert!((q.x - x).abs() <= 0.01 + 1e-9 && (q.y - y).abs() <= 0.01 + 1e-9);
    }
}
