//! A pallet's pose in the laser frame from the returns inside its track's box: the face the
//! scanner sees is fitted by a line (principal axis of the returns); its length tells the
//! 800 mm face from the 1200 mm one, and the centre lies half the other side behind it.

use super::boxes::PxBox;
use super::image::ImageConfig;
use scanbench_types::{Point2, Pose2};
use serde::{Deserialize, Serialize};

/// EPAL 1 footprint: long side (x of the pallet frame), metres.
pub const PALLET_LONG_M: f64 = 1.2;
/// EPAL 1 footprint: short side, metres.
pub const PALLET_SHORT_M: f64 = 0.8;

/// A pose estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PalletPose {
    /// Footprint centre and yaw of the long (1200 mm) axis, laser frame. The yaw is defined
    /// modulo π (the pallet is symmetric).
    pub pose: Pose2,
    /// Length of the fitted face, metres.
    pub face_length_m: f64,
    /// Returns used.
    pub points: usize,
}

/// Fits the pose from the laser-frame `points` of a scan that fall inside `bbox`; `None` with
/// fewer than 4 such returns.
pub fn estimate_pose(points: &[Point2], bbox: &PxBox, img: &ImageConfig) -> Option<PalletPose> {
    let inside: Vec<Point2> = points
        .iter()
        .copied()
        .filter(|&p| {
            let (c, r) = img.to_px(p);
            bbox.contains(c, r)
        })
        .collect();
    if inside.len() < 4 {
        return None;
    }
    let n = inside.len() as f64;
    let mean = inside.iter().fold(Point2::default(), |a, &p| a + p) * (1.0 / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in &inside {
        let d = *p - mean;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let dir = Point2::new(angle.cos(), angle.sin());
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in &inside {
        let t = (*p - mean).dot(dir);
        lo = lo.min(t);
        hi = hi.max(t);
    }
    let length = hi - lo;
    let mid = mean + dir * ((lo + hi) / 2.0);
    // The normal pointing away from the scanner.
    let mut normal = Point2::new(-dir.y, dir.x);
    if normal.dot(mid) < 0.0 {
        normal = normal * -1.0;
    }
    let long_face = length > (PALLET_LONG_M + PALLET_SHORT_M) / 2.0;
    let (depth, long_axis) =
        if long_face { (PALLET_SHORT_M, dir) } else { (PALLET_LONG_M, normal) };
    let center = mid + normal * (depth / 2.0);
    let yaw = long_axis.y.atan2(long_axis.x);
    Some(PalletPose {
        pose: Pose2::new(center.x, center.y, yaw),
        face_length_m: length,
        points: inside.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Returns of the 800 mm face of a pallet whose centre is 2.6 m ahead, long axis along x:
    /// the face at x = 2.0 spans y ±0.4 (blocks only: 0-100, 327.5-472.5, 700-800 mm).
    #[test]
    fn pose_of_a_face_on_pallet() {
        let img = ImageConfig::thesis();
        let mut pts = Vec::new();
        for (a, b) in [(0.0, 0.1), (0.3275, 0.4725), (0.7, 0.8)] {
            let mut y = a;
            while y <= b {
                pts.push(Point2::new(2.0, y - 0.4));
                y += 0.01;
            }
        }
        let bbox = PxBox::around_cells(pts.iter().map(|&p| img.to_px(p)), 3.0).unwrap();
        let est = estimate_pose(&pts, &bbox, &img).unwrap();
        assert!((est.face_length_m - 0.8).abs() < 0.02, "{est:?}");
        assert!((est.pose.x_m - 2.6).abs() < 0.02 && est.pose.y_m.abs() < 0.02, "{est:?}");
        let yaw = est.pose.yaw_rad.rem_euclid(std::f64::consts::PI);
        assert!(yaw.min(std::f64::consts::PI - yaw) < 0.01, "{est:?}");
        assert!(estimate_pose(&pts[..3], &bbox, &img).is_none());
    }
}
