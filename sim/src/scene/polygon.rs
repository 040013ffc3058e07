//! Small exact polygon helpers used by validation, the world and the agents.

use scanbench_types::Point2;

/// Twice the signed area (positive for counter-clockwise vertex order).
pub fn signed_area2(vertices: &[Point2]) -> f64 {
    let n = vertices.len();
    (0..n).map(|i| vertices[i].cross(vertices[(i + 1) % n])).sum()
}

/// Whether `p` lies inside the polygon (even-odd rule; points on an edge may go either way).
pub fn contains(vertices: &[Point2], p: Point2) -> bool {
    let n = vertices.len();
    let mut inside = false;
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (vertices[i], vertices[j]);
        if (a.y > p.y) != (b.y > p.y) {
            let x_cross = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x_cross {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Orientation of `c` relative to the line `a -> b`: +1 left, -1 right, 0 collinear.
fn orient(a: Point2, b: Point2, c: Point2) -> i8 {
    let v = (b - a).cross(c - a);
    if v > 0.0 {
        1
    } else if v < 0.0 {
        -1
    } else {
        0
    }
}

fn on_segment(a: Point2, b: Point2, p: Point2) -> bool {
    p.x >= a.x.min(b.x) && p.x <= a.x.max(b.x) && p.y >= a.y.min(b.y) && p.y <= a.y.max(b.y)
}

/// Whether closed segments `p1 p2` and `q1 q2` share at least one point.
pub fn segments_intersect(p1: Point2, p2: Point2, q1: Point2, q2: Point2) -> bool {
    let (d1, d2) = (orient(q1, q2, p1), orient(q1, q2, p2));
    let (d3, d4) = (orient(p1, p2, q1), orient(p1, p2, q2));
    if d1 * d2 < 0 && d3 * d4 < 0 {
        return true;
    }
    (d1 == 0 && on_segment(q1, q2, p1))
        || (d2 == 0 && on_segment(q1, q2, p2))
        || (d3 == 0 && on_segment(p1, p2, q1))
        || (d4 == 0 && on_segment(p1, p2, q2))
}

/// The first pair of edges `(i, j)` (edge `i` runs from vertex `i` to `i + 1`) of a closed
/// polygon that touch although they are not neighbours, or neighbours that fold back onto each
/// other. `None` for a simple polygon.
pub fn self_intersection(vertices: &[Point2]) -> Option<(usize, usize)> {
    let n = vertices.len();
    let edge = |i: usize| (vertices[i], vertices[(i + 1) % n]);
    for i in 0..n {
        let (a, b) = edge(i);
        // Adjacent edge i+1 shares vertex b: it must not run back along edge i.
        let c = vertices[(i + 2) % n];
        if n > 2 && orient(a, b, c) == 0 && (b - a).dot(c - b) < 0.0 {
            return Some((i, (i + 1) % n));
        }
        for j in (i + 2)..n {
            if i == 0 && j == n - 1 {
                continue; // neighbours through vertex 0
            }
            let (c, d) = edge(j);
            if segments_intersect(a, b, c, d) {
                return Some((i, j));
            }
        }
    }
    None
}

/// The four corners of a rectangle, counter-clockwise.
pub fn box_corners(center: Point2, size_x_m: f64, size_y_m: f64, yaw_rad: f64) -> [Point2; 4] {
    let (hx, hy) = (size_x_m / 2.0, size_y_m / 2.0);
    [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
        .map(|(x, y)| Point2::new(x, y).rotated(yaw_rad) + center)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(v: &[(f64, f64)]) -> Vec<Point2> {
        v.iter().map(|&(x, y)| Point2::new(x, y)).collect()
    }

    #[test]
    fn area_sign_follows_winding() {
        let sq = pts(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)]);
        assert_eq!(signed_area2(&sq), 4.0);
        let rev: Vec<_> = sq.iter().rev().copied().collect();
        assert_eq!(signed_area2(&rev), -4.0);
    }

    #[test]
    fn bow_tie_self_intersects_square_does_not() {
        let bow = pts(&[(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)]);
        assert_eq!(self_intersection(&bow), Some((0, 2)));
        let sq = pts(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
        assert_eq!(self_intersection(&sq), None);
        // An L shape (concave) is simple.
        let l = pts(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]);
        assert_eq!(self_intersection(&l), None);
        // A spike folding back on itself is not.
        let spike = pts(&[(0.0, 0.0), (2.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
        assert!(self_intersection(&spike).is_some());
    }

    #[test]
    fn contains_inside_and_outside() {
        let l = pts(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]);
        assert!(contains(&l, Point2::new(0.5, 1.5)));
        assert!(!contains(&l, Point2::new(1.5, 1.5)));
    }

    #[test]
    fn box_corners_ccw_and_rotated() {
        let c = box_corners(Point2::new(1.0, 1.0), 2.0, 1.0, std::f64::consts::FRAC_PI_2);
        assert!(signed_area2(&c) > 0.0);
        assert!((signed_area2(&c) - 4.0).abs() < 1e-12);
        // After a quarter turn the long side runs along y.
        assert!((c[0].x - 1.5).abs() < 1e-12 && (c[0].y - 0.0).abs() < 1e-12);
    }
}
