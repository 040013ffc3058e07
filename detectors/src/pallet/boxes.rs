//! Axis-aligned boxes in image pixels, intersection over union and non-maximum suppression.

use serde::{Deserialize, Serialize};

/// A box in continuous pixel coordinates: columns `x0..x1`, rows `y0..y1`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PxBox {
    /// Left.
    pub x0: f64,
    /// Top.
    pub y0: f64,
    /// Right (exclusive).
    pub x1: f64,
    /// Bottom (exclusive).
    pub y1: f64,
}

impl PxBox {
    /// A box from its corners (ordered so that `x0 <= x1`, `y0 <= y1`).
    pub fn new(x0: f64, y0: f64, x1: f64, y1: f64) -> Self {
        Self { x0: x0.min(x1), y0: y0.min(y1), x1: x0.max(x1), y1: y0.max(y1) }
    }

    /// The box of a centre and size.
    pub fn from_center(cx: f64, cy: f64, w: f64, h: f64) -> Self {
        Self::new(cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0)
    }

    /// The smallest box around the cells `(col, row)` (each a unit square), grown by `pad` on
    /// every side; `None` without cells.
    pub fn around_cells(cells: impl IntoIterator<Item = (f64, f64)>, pad: f64) -> Option<Self> {
        let mut it = cells.into_iter();
        let (c, r) = it.next()?;
        let mut b = Self::new(c.floor(), r.floor(), c.floor() + 1.0, r.floor() + 1.0);
        for (c, r) in it {
            b.x0 = b.x0.min(c.floor());
            b.y0 = b.y0.min(r.floor());
            b.x1 = b.x1.max(c.floor() + 1.0);
            b.y1 = b.y1.max(r.floor() + 1.0);
        }
        Some(b.padded(pad))
    }

    /// Grown by `pad` on every side.
    pub fn padded(&self, pad: f64) -> Self {
        Self::new(self.x0 - pad, self.y0 - pad, self.x1 + pad, self.y1 + pad)
    }

    /// Grown symmetrically to at least `min` on each side.
    pub fn at_least(&self, min: f64) -> Self {
        let (cx, cy) = self.center();
        Self::from_center(cx, cy, self.width().max(min), self.height().max(min))
    }

    /// Width.
    pub fn width(&self) -> f64 {
        self.x1 - self.x0
    }

    /// Height.
    pub fn height(&self) -> f64 {
        self.y1 - self.y0
    }

    /// Area.
    pub fn area(&self) -> f64 {
        self.width().max(0.0) * self.height().max(0.0)
    }

    /// Centre `(x, y)`.
    pub fn center(&self) -> (f64, f64) {
        ((self.x0 + self.x1) / 2.0, (self.y0 + self.y1) / 2.0)
    }

    /// Whether the point lies inside.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x0 && x < self.x1 && y >= self.y0 && y < self.y1
    }

    /// Intersection over union (0 for disjoint or empty boxes).
    pub fn iou(&self, o: &Self) -> f64 {
        let w = (self.x1.min(o.x1) - self.x0.max(o.x0)).max(0.0);
        let h = (self.y1.min(o.y1) - self.y0.max(o.y0)).max(0.0);
        let inter = w * h;
        let union = self.area() + o.area() - inter;
        if union > 0.0 { inter / union } else { 0.0 }
    }

    /// The whole cells the box covers inside a `size`-square image: `(c0, r0, c1, r1)`,
    /// half-open.
    pub fn clamped_cells(&self, size: usize) -> (usize, usize, usize, usize) {
        let clamp = |v: f64| v.clamp(0.0, size as f64);
        let (c0, r0) = (clamp(self.x0.floor()) as usize, clamp(self.y0.floor()) as usize);
        let (c1, r1) = (clamp(self.x1.ceil()) as usize, clamp(self.y1.ceil()) as usize);
        (c0, r0, c1, r1)
    }

    /// The box under `quarter_turns` × 90° counter-clockwise rotation of a `size`-square image
    /// (see [`super::image::rotate_px`]).
    pub fn rotated(&self, size: usize, quarter_turns: i32) -> Self {
        let s = size as f64;
        let (a, b) = match quarter_turns.rem_euclid(4) {
            0 => ((self.x0, self.y0), (self.x1, self.y1)),
            1 => ((self.y0, s - self.x0), (self.y1, s - self.x1)),
            2 => ((s - self.x0, s - self.y0), (s - self.x1, s - self.y1)),
            _ => ((s - self.y0, self.x0), (s - self.y1, self.x1)),
        };
        Self::new(a.0, a.1, b.0, b.1)
    }
}

/// A box with a detector score.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ScoredBox {
    /// The box.
    pub bbox: PxBox,
    /// Score in [0, 1].
    pub score: f64,
}

/// Greedy non-maximum suppression: boxes by descending score (ties by input order), each kept
/// unless it overlaps a kept one by IoU above `overlap` (thesis: 0.3). Returns the kept boxes
/// in that order.
pub fn nms(boxes: &[ScoredBox], overlap: f64) -> Vec<ScoredBox> {
    let mut order: Vec<usize> = (0..boxes.len()).collect();
    order.sort_by(|&a, &b| boxes[b].score.total_cmp(&boxes[a].score).then(a.cmp(&b)));
    let mut kept: Vec<ScoredBox> = Vec::new();
    for i in order {
        if kept.iter().all(|k| k.bbox.iou(&boxes[i].bbox) <= overlap) {
            kept.push(boxes[i]);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sb(x0: f64, y0: f64, x1: f64, y1: f64, score: f64) -> ScoredBox {
        ScoredBox { bbox: PxBox::new(x0, y0, x1, y1), score }
    }

    #[test]
    fn iou_by_hand() {
        let a = PxBox::new(0.0, 0.0, 10.0, 10.0);
        assert_eq!(a.iou(&a), 1.0);
        // 5 × 10 overlap, union 150.
        assert!((a.iou(&PxBox::new(5.0, 0.0, 15.0, 10.0)) - 50.0 / 150.0).abs() < 1e-12);
        assert_eq!(a.iou(&PxBox::new(20.0, 20.0, 30.0, 30.0)), 0.0);
        assert_eq!(a.iou(&PxBox::new(3.0, 3.0, 3.0, 9.0)), 0.0);
    }

    #[test]
    fn nms_on_hand_built_boxes() {
        let boxes = [
            sb(0.0, 0.0, 10.0, 10.0, 0.8),
            sb(1.0, 0.0, 11.0, 10.0, 0.9), // IoU 0.82 with the first: suppresses it
            sb(6.0, 0.0, 16.0, 10.0, 0.7), // IoU with the best 5/15 = 0.333 > 0.3: suppressed
            sb(8.0, 0.0, 18.0, 10.0, 0.6), // IoU 3/17 = 0.18 with the best: kept
            sb(50.0, 50.0, 60.0, 60.0, 0.1),
        ];
        let kept = nms(&boxes, 0.3);
        let scores: Vec<f64> = kept.iter().map(|b| b.score).collect();
        assert_eq!(scores, vec![0.9, 0.6, 0.1]);
        assert!(nms(&[], 0.3).is_empty());
    }

    #[test]
    fn rotation_of_boxes_follows_the_pixels() {
        let size = 20;
        let b = PxBox::new(2.0, 3.0, 6.0, 5.0);
        for q in 0..4 {
            let r = b.rotated(size, q);
            assert!((r.area() - b.area()).abs() < 1e-12);
            for (c, row) in [(2usize, 3usize), (5, 4), (3, 3)] {
                let (rc, rr) = super::super::image::rotate_px(size, c, row, q);
                assert!(r.contains(rc as f64 + 0.5, rr as f64 + 0.5), "q {q}: {c},{row}");
            }
            assert_eq!(r.rotated(size, 4 - q), b);
        }
    }
}
