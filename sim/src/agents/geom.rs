//! Small planar helpers shared by the agent models.

use crate::plane::{Disc, PlanarScene, Segment};
use scanbench_types::Point2;

/// The closest point of segment `a`-`b` to `p`.
#[inline]
pub(crate) fn closest_on_segment(p: Point2, a: Point2, b: Point2) -> Point2 {
    let (abx, aby) = (b.x - a.x, b.y - a.y);
    let len2 = abx * abx + aby * aby;
    if len2 <= f64::MIN_POSITIVE {
        return a;
    }
    let t = (((p.x - a.x) * abx + (p.y - a.y) * aby) / len2).clamp(0.0, 1.0);
    Point2::new(a.x + abx * t, a.y + aby * t)
}

/// Squared distance from `p` to segment `a`-`b`, square metres.
#[inline]
pub(crate) fn segment_dist2(p: Point2, a: Point2, b: Point2) -> f64 {
    let q = closest_on_segment(p, a, b);
    let (dx, dy) = (p.x - q.x, p.y - q.y);
    dx * dx + dy * dy
}

/// Euclidean length without `hypot` (which is slow and needs no overflow care here).
#[inline]
pub(crate) fn length(v: Point2) -> f64 {
    (v.x * v.x + v.y * v.y).sqrt()
}

/// Distance from `p` to the surface of an obstacle and the unit vector pointing from the
/// obstacle to `p` (away from it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Clearance {
    /// Distance from `p` to the obstacle's surface, metres (negative inside a disc).
    pub distance_m: f64,
    /// Unit vector from the obstacle towards `p`.
    pub away: Point2,
}

/// Clearance of `p` from a segment; `None` only for a degenerate segment containing `p`.
#[inline]
pub(crate) fn segment_clearance(p: Point2, s: &Segment) -> Option<Clearance> {
    let q = closest_on_segment(p, s.a, s.b);
    let (dx, dy) = (p.x - q.x, p.y - q.y);
    let n = (dx * dx + dy * dy).sqrt();
    if n > 1e-12 {
        return Some(Clearance { distance_m: n, away: Point2::new(dx / n, dy / n) });
    }
    // On the segment: push to the outward side (right of a -> b) of a closed shape edge.
    let (abx, aby) = (s.b.x - s.a.x, s.b.y - s.a.y);
    let len = (abx * abx + aby * aby).sqrt();
    (len > 1e-12).then(|| Clearance { distance_m: 0.0, away: Point2::new(aby / len, -abx / len) })
}

/// Clearance of `p` from a disc's surface; `None` when `p` is at its centre.
#[inline]
pub(crate) fn disc_clearance(p: Point2, c: Point2, radius_m: f64) -> Option<Clearance> {
    let (dx, dy) = (p.x - c.x, p.y - c.y);
    let n = (dx * dx + dy * dy).sqrt();
    (n > 1e-12).then(|| Clearance { distance_m: n - radius_m, away: Point2::new(dx / n, dy / n) })
}

/// Whether a label belongs to a person (legs are the crowd's own, never an obstacle for it).
pub(crate) fn is_leg_disc(d: &Disc) -> bool {
    d.label.is_leg()
}

/// The smallest clearance of a disc of `radius_m` at `p` from the static obstacles, with a
/// description of the obstacle. Leg discs in `scene` are ignored.
pub(crate) fn worst_obstacle(
    p: Point2,
    radius_m: f64,
    scene: &PlanarScene,
) -> Option<(Clearance, String)> {
    let mut worst: Option<(Clearance, String)> = None;
    let mut consider = |c: Option<Clearance>, what: &dyn Fn() -> String| {
        if let Some(c) = c {
            let gap = c.distance_m - radius_m;
            if worst.as_ref().is_none_or(|(w, _)| gap < w.distance_m - radius_m) {
                worst = Some((c, what()));
            }
        }
    };
    for (i, s) in scene.segments.iter().enumerate() {
        consider(segment_clearance(p, s), &|| format!("segment {i}"));
    }
    for (i, d) in scene.discs.iter().enumerate().filter(|(_, d)| !is_leg_disc(d)) {
        consider(disc_clearance(p, d.center, d.radius_m), &|| format!("disc {i}"));
    }
    worst
}

/// Signed area of a polygon (positive counter-clockwise), square metres.
pub(crate) fn polygon_area(poly: &[Point2]) -> f64 {
    let n = poly.len();
    (0..n).map(|i| poly[i].cross(poly[(i + 1) % n])).sum::<f64>() / 2.0
}

/// Even-odd point-in-polygon test.
pub(crate) fn point_in_polygon(p: Point2, poly: &[Point2]) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Distance from `p` to the boundary of `poly`, metres.
pub(crate) fn polygon_boundary_distance(p: Point2, poly: &[Point2]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| p.dist(closest_on_segment(p, poly[i], poly[(i + 1) % n])))
        .fold(f64::INFINITY, f64::min)
}
