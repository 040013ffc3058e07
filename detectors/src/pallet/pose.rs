//! A pallet's pose in the laser frame from the returns inside its track's box.
//!
//! The footprint is fitted as a rectangle seen from the scanner: search-based rectangle
//! fitting with the closeness criterion (Zhang et al., "Efficient L-shape fitting for vehicle
//! detection using laser scanners", IV 2017) finds the orientation at which the returns lie
//! closest to the edges of their bounding rectangle. That is right whether one face is seen or
//! two (an L), and returns from blocks seen through the gaps, which lie inside the rectangle,
//! barely move it. The faces facing the scanner are the rectangle's near edges. The gaps
//! between the blocks on a face tell the 1200 mm side (382.5 mm gaps) from the 800 mm one
//! (227.5 mm), even when the box shows only part of the face; without a gap seen, a face
//! longer than 800 mm is the long one, and of two faces the longer. The centre lies half the
//! footprint behind each seen face.

use super::boxes::PxBox;
use super::image::ImageConfig;
use super::tracker::TrackState;
use scanbench_types::{Point2, Pose2};
use serde::{Deserialize, Serialize};

/// EPAL 1 footprint: long side (x of the pallet frame), metres.
pub const PALLET_LONG_M: f64 = 1.2;
/// EPAL 1 footprint: short side, metres.
pub const PALLET_SHORT_M: f64 = 0.8;

/// Returns within this distance of a near edge belong to that face, metres.
const FACE_TOLERANCE_M: f64 = 0.04;
/// Added to a return's distance to the nearest edge in the closeness score (Zhang et al.'s
/// `d0`), metres: about the S3000's range noise.
const CLOSENESS_FLOOR_M: f64 = 0.01;
/// A face counts as seen with this many returns spanning at least `MIN_FACE_M`.
const MIN_FACE_POINTS: usize = 3;
const MIN_FACE_M: f64 = 0.08;

/// A pose estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PalletPose {
    /// Footprint centre and yaw of the long (1200 mm) axis, laser frame. The yaw is defined
    /// modulo π (the pallet is symmetric).
    pub pose: Pose2,
    /// Length of the longest face seen, metres.
    pub face_length_m: f64,
    /// Returns used.
    pub points: usize,
}

/// Returns closer than this are linked into one pallet's cluster, metres: more than the
/// widest gap between blocks (382.5 mm), less than the free floor around a pallet.
const LINK_M: f64 = 0.45;
/// A cluster reaches at most this far from the track box's centre, metres: the footprint's
/// half diagonal (0.72 m) plus how far a tracked box's centre strays from the pallet's.
const REACH_M: f64 = 1.2;
/// The footprint's diagonal plus noise: no two returns of one pallet are farther apart.
const MAX_SPREAD_M: f64 = 1.5;

/// The pose of every shown track ([`estimate_pose`]): what a robot docking to pallets computes
/// each frame from its scan and its tracks. `(track id, pose)` in track order; tracks without
/// a fit (fewer than 4 returns) are left out.
pub fn shown_track_poses(
    tracks: &[TrackState],
    points: &[Point2],
    img: &ImageConfig,
) -> Vec<(u64, PalletPose)> {
    tracks
        .iter()
        .filter(|t| t.shown)
        .filter_map(|t| estimate_pose(points, &t.bbox, img).map(|p| (t.id, p)))
        .collect()
}

/// Fits the pose from the laser-frame `points` of a scan (those of the image window). The
/// returns inside `bbox` seed a cluster that grows through returns closer than `LINK_M` to
/// it, up to `REACH_M` from the box: a tracked box is smoothed and lags, and a box that shows
/// only part of a face would make a cut look like the pallet's edge. `None` with fewer than 4
/// returns.
pub fn estimate_pose(points: &[Point2], bbox: &PxBox, img: &ImageConfig) -> Option<PalletPose> {
    let (cx, cy) = bbox.center();
    let centre = img.to_laser(cx, cy);
    let near: Vec<Point2> =
        points.iter().copied().filter(|&p| (p - centre).norm() <= REACH_M).collect();
    let seeds: Vec<usize> = (0..near.len())
        .filter(|&i| {
            let (c, r) = img.to_px(near[i]);
            bbox.contains(c, r)
        })
        .collect();
    if seeds.is_empty() {
        return None;
    }
    let n = seeds.len() as f64;
    let centroid = seeds.iter().fold(Point2::default(), |a, &i| a + near[i]) * (1.0 / n);
    // Nearest to the seeds' centroid first; a return joins only while the cluster stays
    // within the footprint's diagonal (a neighbouring pallet a few cm away is linked too, but
    // cannot join once this pallet's far side has).
    let key = |i: usize| std::cmp::Reverse(((near[i] - centroid).norm() * 1e6) as u64);
    let mut member = vec![false; near.len()];
    let mut members: Vec<usize> = Vec::new();
    let mut queued = vec![false; near.len()];
    let mut heap: std::collections::BinaryHeap<(std::cmp::Reverse<u64>, usize)> =
        seeds.iter().map(|&i| (key(i), i)).collect();
    for &i in &seeds {
        queued[i] = true;
    }
    while let Some((_, i)) = heap.pop() {
        if members.iter().any(|&m| (near[m] - near[i]).norm() > MAX_SPREAD_M) {
            continue;
        }
        member[i] = true;
        members.push(i);
        for j in 0..near.len() {
            if !queued[j] && (near[j] - near[i]).norm() < LINK_M {
                queued[j] = true;
                heap.push((key(j), j));
            }
        }
    }
    let cluster: Vec<Point2> =
        near.iter().zip(&member).filter(|&(_, &m)| m).map(|(&p, _)| p).collect();
    let fit = fit_footprint(&cluster)?;
    if fit.face_length_m <= PALLET_LONG_M + 2.0 * FACE_TOLERANCE_M {
        return Some(fit);
    }
    // A face longer than any pallet's: a neighbour side by side joined the cluster. The box's
    // own returns are then the better evidence.
    let own: Vec<Point2> = seeds.iter().map(|&i| near[i]).collect();
    fit_footprint(&own).or(Some(fit))
}

/// Coordinates of `pts` along `e1 = (cos θ, sin θ)` and `e2 = (−sin θ, cos θ)`.
fn project(pts: &[Point2], theta: f64) -> (Vec<f64>, Vec<f64>) {
    let (s, c) = theta.sin_cos();
    pts.iter().map(|p| (p.x * c + p.y * s, -p.x * s + p.y * c)).unzip()
}

fn span(v: impl IntoIterator<Item = f64>) -> (f64, f64) {
    v.into_iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
}

/// Zhang et al.'s closeness score of orientation `theta`, smoothed: Σ 1 / (d + d0), `d` a
/// return's distance to the nearest edge of the bounding rectangle (their `max(d, d0)` ties
/// every orientation within `d0` of a straight face; the sum peaks at the exact one).
fn closeness(pts: &[Point2], theta: f64) -> f64 {
    let (c1, c2) = project(pts, theta);
    let ((lo1, hi1), (lo2, hi2)) = (span(c1.iter().copied()), span(c2.iter().copied()));
    c1.iter()
        .zip(&c2)
        .map(|(&a, &b)| {
            let d1 = (hi1 - a).min(a - lo1);
            let d2 = (hi2 - b).min(b - lo2);
            1.0 / (d1.min(d2) + CLOSENESS_FLOOR_M)
        })
        .sum()
}

/// The orientation in `[0, π/2)` that maximises [`closeness`]: 1° steps, then 0.05° around
/// the best (ties keep the first).
fn best_orientation(pts: &[Point2]) -> f64 {
    let argmax = |cands: &mut dyn Iterator<Item = f64>| {
        let mut best = (f64::NEG_INFINITY, 0.0);
        for t in cands {
            let score = closeness(pts, t);
            if score > best.0 {
                best = (score, t);
            }
        }
        best.1
    };
    let coarse = argmax(&mut (0..90).map(|i| f64::from(i).to_radians()));
    argmax(&mut (-20..=20).map(|i| coarse + (0.05 * f64::from(i)).to_radians()))
}

/// A face seen along one axis: its edge coordinate, the direction into the footprint, the
/// returns' span along the face, and the widest gap between consecutive returns on it.
#[derive(Debug, Clone, Copy)]
struct Face {
    edge: f64,
    inward: f64,
    length: f64,
    /// Middle of the returns' span along the face.
    mid: f64,
    gap: f64,
    points: usize,
}

/// Gaps between blocks along a face at block height: 227.5 mm on the 800 mm face, 382.5 mm
/// on the 1200 mm one. A widest gap in `SHORT_GAP_M` is the short face's, above `LONG_GAP_M`
/// the long face's.
const SHORT_GAP_M: std::ops::Range<f64> = 0.15..0.30;
const LONG_GAP_M: f64 = 0.30;

impl Face {
    /// Whether this is the 1200 mm face: `Some` when its block gaps or its length say so.
    fn is_long(&self) -> Option<bool> {
        if self.gap >= LONG_GAP_M || self.length > PALLET_SHORT_M + 2.0 * FACE_TOLERANCE_M {
            Some(true)
        } else if SHORT_GAP_M.contains(&self.gap) {
            Some(false)
        } else {
            None
        }
    }
}

/// The face whose edge is `lo` (seen when the scanner, at coordinate 0, is below it) or `hi`
/// (seen from above), from the returns' coordinates across (`c`) and along (`along`) it.
fn near_face(c: &[f64], along: &[f64], lo: f64, hi: f64) -> Option<Face> {
    let (edge, inward) = if lo > 0.0 {
        (lo, 1.0)
    } else if hi < 0.0 {
        (hi, -1.0)
    } else {
        return None;
    };
    let mut on: Vec<f64> = c
        .iter()
        .zip(along)
        .filter(|&(&x, _)| (x - edge).abs() <= FACE_TOLERANCE_M)
        .map(|(_, &a)| a)
        .collect();
    on.sort_by(f64::total_cmp);
    let (a, b) = span(on.iter().copied());
    let gap = on.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    (on.len() >= MIN_FACE_POINTS && b - a >= MIN_FACE_M).then_some(Face {
        edge,
        inward,
        length: b - a,
        mid: (a + b) / 2.0,
        gap,
        points: on.len(),
    })
}

/// The footprint from laser-frame returns of one pallet; `None` with fewer than 4 returns or
/// no face seen.
pub fn fit_footprint(pts: &[Point2]) -> Option<PalletPose> {
    if pts.len() < 4 {
        return None;
    }
    let theta = best_orientation(pts);
    let (c1, c2) = project(pts, theta);
    let ((lo1, hi1), (lo2, hi2)) = (span(c1.iter().copied()), span(c2.iter().copied()));
    // Face `a` is perpendicular to e1 (runs along e2), face `b` perpendicular to e2.
    let a = near_face(&c1, &c2, lo1, hi1);
    let b = near_face(&c2, &c1, lo2, hi2);
    if a.is_none() && b.is_none() {
        return None;
    }
    // Which side is the long one: the faces' block gaps vote (weighted by their returns),
    // then their lengths decide.
    let vote = |f: Option<Face>, long_sign: f64| {
        f.and_then(|f| {
            f.is_long().map(|l| if l { long_sign } else { -long_sign } * f.points as f64)
        })
        .unwrap_or(0.0)
    };
    // Face `a` runs along e2: long `a` means the long axis is e2 (+); long `b` means e1 (−).
    let votes = vote(a, 1.0) + vote(b, -1.0);
    let mid = (PALLET_LONG_M + PALLET_SHORT_M) / 2.0;
    let long_is_e2 = if votes != 0.0 {
        votes > 0.0
    } else {
        match (a, b) {
            (Some(a), Some(b)) => a.length >= b.length,
            (Some(a), None) => a.length > mid,
            (None, Some(b)) => b.length <= mid,
            (None, None) => unreachable!("checked above"),
        }
    };
    let (dim1, dim2) =
        if long_is_e2 { (PALLET_SHORT_M, PALLET_LONG_M) } else { (PALLET_LONG_M, PALLET_SHORT_M) };
    // Behind a seen face by half the footprint; along an axis with no face across it, the
    // middle of the face along it (not of all returns: blocks behind, or a neighbouring
    // pallet's sides, may widen those).
    let centre_along = |across: Option<Face>, along: Option<Face>, dim: f64| match (across, along) {
        (Some(f), _) => f.edge + f.inward * dim / 2.0,
        (None, Some(f)) => f.mid,
        (None, None) => unreachable!("one face is seen"),
    };
    let m1 = centre_along(a, b, dim1);
    let m2 = centre_along(b, a, dim2);
    let (s, c) = theta.sin_cos();
    let centre = Point2::new(m1 * c - m2 * s, m1 * s + m2 * c);
    let yaw = if long_is_e2 { theta + std::f64::consts::FRAC_PI_2 } else { theta };
    let face_length_m = a.map_or(0.0, |f| f.length).max(b.map_or(0.0, |f| f.length));
    Some(PalletPose { pose: Pose2::new(centre.x, centre.y, yaw), face_length_m, points: pts.len() })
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
    /// The S3000's returns (0.25° steps over ±95°, no noise) off the nine blocks of an EPAL
    /// pallet (the 6 cm plane cuts the blocks) whose centre and long axis are `pose`.
    fn scan_of_blocks(pose: Pose2) -> Vec<Point2> {
        scan_of_pallets(&[pose])
    }

    /// As [`scan_of_blocks`] for several pallets (each beam keeps its nearest hit).
    fn scan_of_pallets(poses: &[Pose2]) -> Vec<Point2> {
        let (xs, ys) = ([0.0, 0.5275, 1.055], [0.0, 0.3275, 0.7]);
        let mut blocks = Vec::new();
        for &x in &xs {
            for (j, &y) in ys.iter().enumerate() {
                let wy = if j == 1 { 0.145 } else { 0.1 };
                blocks.push([x - 0.6, x + 0.145 - 0.6, y - 0.4, y + wy - 0.4]);
            }
        }
        let mut pts = Vec::new();
        for i in 0..=760 {
            let a = (-95.0 + 0.25 * f64::from(i)).to_radians();
            let d = Point2::new(a.cos(), a.sin());
            let mut best = f64::INFINITY;
            for (pose, [x0, x1, y0, y1]) in
                poses.iter().flat_map(|p| blocks.iter().map(move |b| (p, b)))
            {
                // The ray in the pallet frame.
                let o = pose.inverse_transform_point(Point2::default());
                let (s, c) = pose.yaw_rad.sin_cos();
                let dl = Point2::new(d.x * c + d.y * s, -d.x * s + d.y * c);
                let (tx0, tx1) = ((x0 - o.x) / dl.x, (x1 - o.x) / dl.x);
                let (ty0, ty1) = ((y0 - o.y) / dl.y, (y1 - o.y) / dl.y);
                let t_in = tx0.min(tx1).max(ty0.min(ty1));
                let t_out = tx0.max(tx1).min(ty0.max(ty1));
                if t_in <= t_out && t_in > 0.0 {
                    best = best.min(t_in);
                }
            }
            if best.is_finite() {
                pts.push(d * best);
            }
        }
        pts
    }

    /// Face-on, side-on and oblique views (one face or an L, blocks behind seen through the
    /// gaps): the fitted footprint is within 2 cm and 1° of the truth.
    #[test]
    fn footprint_from_ray_cast_blocks() {
        let cases = [
            (2.6, 0.0, 0.0),
            (2.5, 0.4, 90.0),
            (2.8, -0.5, 30.0),
            (3.0, 0.8, -50.0),
            (2.2, -1.0, 120.0),
            (3.5, 1.5, 75.0),
        ];
        for (x, y, yaw_deg) in cases {
            let truth = Pose2::new(x, y, f64::to_radians(yaw_deg));
            let pts = scan_of_blocks(truth);
            let est = fit_footprint(&pts).unwrap_or_else(|| panic!("no fit at {truth:?}"));
            let pos = ((est.pose.x_m - x).powi(2) + (est.pose.y_m - y).powi(2)).sqrt();
            let dyaw = (est.pose.yaw_rad - truth.yaw_rad).rem_euclid(std::f64::consts::PI);
            let dyaw = dyaw.min(std::f64::consts::PI - dyaw).to_degrees();
            assert!(pos < 0.02 && dyaw < 1.0, "truth {truth:?}: {est:?} ({pos} m, {dyaw}°)");
        }
    }
    /// Part of a face (a track box that cuts the pallet): the block gaps still tell the long
    /// face from the short one, though the clipped face is shorter than 800 mm.
    #[test]
    fn clipped_faces_keep_their_side() {
        for (yaw_deg, long) in [(90.0, true), (0.0, false)] {
            let truth = Pose2::new(2.5, 0.3, f64::to_radians(yaw_deg));
            let pts: Vec<Point2> =
                scan_of_blocks(truth).into_iter().filter(|p| p.y < 0.3 + 0.05).collect();
            let est = fit_footprint(&pts).unwrap();
            assert!(est.face_length_m < 0.7, "{est:?}");
            let along_x = est.pose.yaw_rad.cos().abs() > 0.99;
            let along_y = est.pose.yaw_rad.sin().abs() > 0.99;
            assert!(if long { along_y } else { along_x }, "yaw {yaw_deg}: {est:?}");
        }
    }
    /// A track box over part of a pallet (a corner of its 1200 mm face) with a wall 2 m
    /// behind it: the cluster grows to the whole pallet and stops before the wall.
    #[test]
    fn partial_box_grows_to_the_pallet() {
        let img = ImageConfig::thesis();
        let truth = Pose2::new(3.0, 0.1, f64::to_radians(90.0));
        let mut pts = scan_of_blocks(truth);
        let corner: Vec<Point2> = pts.iter().copied().filter(|p| p.y > 0.35).collect();
        let bbox = PxBox::around_cells(corner.iter().map(|&p| img.to_px(p)), 2.0).unwrap();
        pts.extend((0..200).map(|i| Point2::new(5.0, -1.0 + 0.01 * f64::from(i))));
        let est = estimate_pose(&pts, &bbox, &img).unwrap();
        let pos = ((est.pose.x_m - 3.0).powi(2) + (est.pose.y_m - 0.1).powi(2)).sqrt();
        assert!(pos < 0.03 && est.pose.yaw_rad.sin().abs() > 0.999, "{est:?}");
        assert!(fit_footprint(&corner).is_some_and(|c| (c.pose.y_m - 0.1).abs() > 0.1));
    }
    /// Two pallets side by side, 10 cm apart, the robot close: the grown cluster takes in
    /// both, its face is longer than a pallet's, and the box's own returns decide.
    #[test]
    fn a_neighbour_side_by_side_does_not_merge() {
        let img = ImageConfig::thesis();
        let (a, b) = (
            Pose2::new(1.2, -0.65, f64::to_radians(90.0)),
            Pose2::new(1.2, 0.65, f64::to_radians(90.0)),
        );
        let pts = scan_of_pallets(&[a, b]);
        let own: Vec<Point2> = pts.iter().copied().filter(|p| p.y < -0.04).collect();
        let bbox = PxBox::around_cells(own.iter().map(|&p| img.to_px(p)), 2.0).unwrap();
        let est = estimate_pose(&pts, &bbox, &img).unwrap();
        let pos = ((est.pose.x_m - a.x_m).powi(2) + (est.pose.y_m - a.y_m).powi(2)).sqrt();
        assert!(pos < 0.03 && est.pose.yaw_rad.sin().abs() > 0.999, "{est:?}");
    }
}
