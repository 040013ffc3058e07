//! Tests of the PeTra pipeline: hand-built scans, the published golden vectors, trackers.

mod contours;
mod golden;
mod published;
mod raster;
mod scenes;
mod tracker;

use scanbench_types::{LaserScan, Point2};

/// URG-04LX-UG01 as in the golden file: 682 beams from -2.0862 rad, 2π/1024 apart.
pub(super) fn urg_scan(ranges: Vec<f32>) -> LaserScan {
    let angle_min = -2.086_214_f32;
    let angle_increment = 0.006_136_f32;
    LaserScan {
        stamp_s: 0.0,
        frame_id: "laser".into(),
        angle_min,
        angle_max: angle_min + angle_increment * (ranges.len().max(1) - 1) as f32,
        angle_increment,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.02,
        range_max: 5.6,
        ranges,
        intensities: vec![],
    }
}

/// Exact ranges (corrected beam geometry, `angle_min + i inc`) of a scene of discs and an
/// optional wall `x = wall_x_m` in front of the laser.
pub(super) fn cast(discs: &[(Point2, f64)], wall_x_m: Option<f64>) -> LaserScan {
    let mut scan = urg_scan(vec![f32::INFINITY; 682]);
    for i in 0..scan.ranges.len() {
        let a = scan.beam_angle(i);
        let d = Point2::new(a.cos(), a.sin());
        let mut best = f64::INFINITY;
        if let Some(w) = wall_x_m
            && d.x > 1e-9
        {
            best = best.min(w / d.x);
        }
        for &(c, r) in discs {
            let b = d.dot(c);
            let disc = b * b - (c.dot(c) - r * r);
            if disc >= 0.0 {
                let t = b - disc.sqrt();
                if t > 0.0 {
                    best = best.min(t);
                }
            }
        }
        if best <= 5.6 {
            scan.ranges[i] = best as f32;
        }
    }
    scan
}
