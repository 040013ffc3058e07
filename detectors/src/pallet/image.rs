//! Scans drawn as the thesis' 250 × 250 images of a 6 m × 5 m window in front of the scanner.
//!
//! Laser frame (REP-103: x forward, y left) to pixels: the scanner sits at the bottom centre,
//! forward is up, left is left (`col = (3 − y) / 6 · 250`, `row = (5 − x) / 5 · 250`), so a
//! pixel is 2.4 cm wide and 2 cm tall. The original's look (mirrored left-right, thicker dots)
//! is an option; the default is the clean rasterisation, one pixel per return.

use super::boxes::PxBox;
use scanbench_types::{LaserScan, Point2};
use serde::{Deserialize, Serialize};

/// Geometry and look of the scan images.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImageConfig {
    /// Image side, pixels (thesis: 250).
    pub size_px: usize,
    /// Width of the window, metres, centred on the scanner (thesis: 6).
    pub lateral_m: f64,
    /// Depth of the window ahead of the scanner, metres (thesis: 5).
    pub forward_m: f64,
    /// Dot radius, pixels (0: one pixel per return).
    pub dot_radius_px: usize,
    /// Mirror left-right as the original images are.
    pub mirrored: bool,
}

impl ImageConfig {
    /// The clean default: 250 px, 6 m × 5 m, one pixel per return, not mirrored.
    pub fn thesis() -> Self {
        Self { size_px: 250, lateral_m: 6.0, forward_m: 5.0, dot_radius_px: 0, mirrored: false }
    }

    /// The original's look: mirrored, dots of radius 2.
    pub fn original_look() -> Self {
        Self { dot_radius_px: 2, mirrored: true, ..Self::thesis() }
    }

    /// Checks the geometry.
    pub fn validate(&self) -> Result<(), String> {
        if !(8..=4096).contains(&self.size_px) {
            return Err(format!("image size_px must be 8..=4096, got {}", self.size_px));
        }
        for (name, v) in [("lateral_m", self.lateral_m), ("forward_m", self.forward_m)] {
            if !(v.is_finite() && v > 0.1 && v < 100.0) {
                return Err(format!("image {name} must be in (0.1, 100) m, got {v}"));
            }
        }
        if self.dot_radius_px > 8 {
            return Err(format!("dot_radius_px must be <= 8, got {}", self.dot_radius_px));
        }
        Ok(())
    }

    /// Continuous pixel coordinates `(col, row)` of a laser-frame point (may lie outside).
    pub fn to_px(&self, p: Point2) -> (f64, f64) {
        let s = self.size_px as f64;
        let lateral = if self.mirrored { p.y } else { -p.y };
        ((lateral / self.lateral_m + 0.5) * s, (1.0 - p.x / self.forward_m) * s)
    }

    /// The laser-frame point at continuous pixel coordinates (inverse of [`Self::to_px`]).
    pub fn to_laser(&self, col: f64, row: f64) -> Point2 {
        let s = self.size_px as f64;
        let lateral = (col / s - 0.5) * self.lateral_m;
        let y = if self.mirrored { lateral } else { -lateral };
        Point2::new((1.0 - row / s) * self.forward_m, y)
    }

    /// The pixel a point falls in, if inside the window.
    pub fn pixel_of(&self, p: Point2) -> Option<(usize, usize)> {
        let (c, r) = self.to_px(p);
        let s = self.size_px as f64;
        (c >= 0.0 && r >= 0.0 && c < s && r < s).then_some((c as usize, r as usize))
    }
}

/// One scan as a binary image (row-major, 1 = a return). The network input puts it in three
/// identical channels as the thesis' RGB images; [`ScanImage::rgb`] gives the picture (black
/// returns on white).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScanImage {
    /// Side, pixels.
    pub size: usize,
    /// `size × size` cells, 0 or 1.
    pub cells: Vec<u8>,
}

impl ScanImage {
    /// An empty image.
    pub fn blank(size: usize) -> Self {
        Self { size, cells: vec![0; size * size] }
    }

    /// Draws every finite in-range return of `scan` inside the window.
    pub fn from_scan(scan: &LaserScan, cfg: &ImageConfig) -> Self {
        Self::from_points(scan.points().map(|(_, p)| p), cfg)
    }

    /// Draws laser-frame points.
    pub fn from_points(points: impl IntoIterator<Item = Point2>, cfg: &ImageConfig) -> Self {
        let mut img = Self::blank(cfg.size_px);
        let r = cfg.dot_radius_px as i64;
        for p in points {
            let Some((c, row)) = cfg.pixel_of(p) else { continue };
            for dy in -r..=r {
                for dx in -r..=r {
                    if dx * dx + dy * dy <= r * r {
                        img.set(c as i64 + dx, row as i64 + dy);
                    }
                }
            }
        }
        img
    }

    fn set(&mut self, col: i64, row: i64) {
        let s = self.size as i64;
        if (0..s).contains(&col) && (0..s).contains(&row) {
            self.cells[(row * s + col) as usize] = 1;
        }
    }

    /// Cell at `(col, row)`.
    pub fn get(&self, col: usize, row: usize) -> u8 {
        self.cells[row * self.size + col]
    }

    /// Occupied cells.
    pub fn count(&self) -> usize {
        self.cells.iter().filter(|&&c| c > 0).count()
    }

    /// Rotated by `quarter_turns` × 90° counter-clockwise (as seen on screen).
    pub fn rotated(&self, quarter_turns: i32) -> Self {
        let mut out = Self::blank(self.size);
        for row in 0..self.size {
            for col in 0..self.size {
                if self.get(col, row) > 0 {
                    let (c, r) = rotate_px(self.size, col, row, quarter_turns);
                    out.cells[r * self.size + c] = 1;
                }
            }
        }
        out
    }

    /// Everything outside `b` cleared (the classifier's "box pasted on a white canvas").
    pub fn masked_to(&self, b: &PxBox) -> Self {
        let mut out = Self::blank(self.size);
        let (c0, r0, c1, r1) = b.clamped_cells(self.size);
        for row in r0..r1 {
            for col in c0..c1 {
                out.cells[row * self.size + col] = self.get(col, row);
            }
        }
        out
    }

    /// The picture: black returns on white, RGB, row-major.
    pub fn rgb(&self) -> Vec<u8> {
        self.cells.iter().flat_map(|&c| if c > 0 { [0u8; 3] } else { [255u8; 3] }).collect()
    }

    /// The region `b` resampled to `out × out` (each output pixel the maximum of the cells it
    /// covers, so thin returns survive downscaling), into `dst` (`out² × channels`, the value
    /// repeated in every channel).
    pub fn crop_into(&self, b: &PxBox, out: usize, channels: usize, dst: &mut [f32]) {
        self.crop_cells_into(b, (0, 0, self.size, self.size), out, channels, dst);
    }

    /// `self.masked_to(mask).crop_into(b, out, channels, dst)` without the masked copy, and
    /// computing only the output pixels that cover a cell of `mask` (the others are zero).
    pub fn crop_masked_into(
        &self,
        mask: &PxBox,
        b: &PxBox,
        out: usize,
        channels: usize,
        dst: &mut [f32],
    ) {
        self.crop_cells_into(b, mask.clamped_cells(self.size), out, channels, dst);
    }

    /// [`ScanImage::crop_into`] reading only the cells `c0..c1 × r0..r1` of `keep` (the rest
    /// counts as empty). Each output pixel's cell range depends only on its row or its column,
    /// so both are computed once per row and per column.
    fn crop_cells_into(
        &self,
        b: &PxBox,
        keep: (usize, usize, usize, usize),
        out: usize,
        channels: usize,
        dst: &mut [f32],
    ) {
        debug_assert_eq!(dst.len(), out * out * channels);
        dst.fill(0.0);
        let (c0, r0, c1, r1) = keep;
        // Cells `lo..hi` (clamped to `keep`) covered by output pixel `o` along one axis.
        let ranges = |start: f64, len: f64, k0: usize, k1: usize| -> Vec<(usize, usize)> {
            (0..out)
                .map(|o| {
                    let a = start + len * o as f64 / out as f64;
                    let z = start + len * (o + 1) as f64 / out as f64;
                    let (lo, hi) = (a.floor() as i64, (z.ceil() as i64).max(a.floor() as i64 + 1));
                    let lo = lo.clamp(k0 as i64, k1 as i64) as usize;
                    (lo, (hi.clamp(k0 as i64, k1 as i64) as usize).max(lo))
                })
                .collect()
        };
        let (w, h) = (b.width().max(1e-9), b.height().max(1e-9));
        let rows = ranges(b.y0, h, r0.min(self.size), r1.min(self.size));
        let cols = ranges(b.x0, w, c0.min(self.size), c1.min(self.size));
        let s = self.size;
        for (oy, &(ya, yb)) in rows.iter().enumerate() {
            if ya == yb {
                continue;
            }
            for (ox, &(xa, xb)) in cols.iter().enumerate() {
                if xa == xb {
                    continue;
                }
                let hit =
                    (ya..yb).any(|y| self.cells[y * s + xa..y * s + xb].iter().any(|&c| c > 0));
                if hit {
                    dst[(oy * out + ox) * channels..][..channels].fill(1.0);
                }
            }
        }
    }

    /// The whole image as a network input, `size² × channels`.
    pub fn to_input(&self, channels: usize) -> Vec<f32> {
        self.cells.iter().flat_map(|&c| std::iter::repeat_n(f32::from(c), channels)).collect()
    }
}

/// Where pixel `(col, row)` of a `size`-square image goes under `quarter_turns` × 90°
/// counter-clockwise.
pub fn rotate_px(size: usize, col: usize, row: usize, quarter_turns: i32) -> (usize, usize) {
    let last = size - 1;
    match quarter_turns.rem_euclid(4) {
        0 => (col, row),
        1 => (row, last - col),
        2 => (last - col, last - row),
        _ => (last - row, col),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    /// The resampling as first written: per output pixel, its cell range and a scan of it.
    fn crop_reference(img: &ScanImage, b: &PxBox, out: usize, channels: usize) -> Vec<f32> {
        let mut dst = vec![0.0; out * out * channels];
        let (w, h) = (b.width().max(1e-9), b.height().max(1e-9));
        let s = img.size as i64;
        for oy in 0..out {
            let ry0 = b.y0 + h * oy as f64 / out as f64;
            let ry1 = b.y0 + h * (oy + 1) as f64 / out as f64;
            for ox in 0..out {
                let rx0 = b.x0 + w * ox as f64 / out as f64;
                let rx1 = b.x0 + w * (ox + 1) as f64 / out as f64;
                let (ya, yb) =
                    (ry0.floor() as i64, (ry1.ceil() as i64).max(ry0.floor() as i64 + 1));
                let (xa, xb) =
                    (rx0.floor() as i64, (rx1.ceil() as i64).max(rx0.floor() as i64 + 1));
                let mut v = 0.0;
                for y in ya.max(0)..yb.min(s) {
                    for x in xa.max(0)..xb.min(s) {
                        if img.cells[(y * s + x) as usize] > 0 {
                            v = 1.0;
                        }
                    }
                }
                dst[(oy * out + ox) * channels..][..channels].fill(v);
            }
        }
        dst
    }

    /// Crops and masked crops match the per-pixel reference exactly, for boxes inside, across
    /// and outside the image, smaller and larger than the output, at fractional corners.
    #[test]
    fn crops_match_the_per_pixel_reference() {
        let mut rng = StdRng::seed_from_u64(17);
        let size = 60;
        let mut img = ScanImage::blank(size);
        for _ in 0..300 {
            let (c, r) = (rng.random_range(0..size as i64), rng.random_range(0..size as i64));
            img.set(c, r);
        }
        let mut corner = || rng.random_range(-15.0..75.0f64);
        for case in 0..200 {
            let (x0, y0) = (corner(), corner());
            let b = if case % 4 == 0 {
                // The classifier's crop: the whole image.
                PxBox::new(0.0, 0.0, size as f64, size as f64)
            } else if case % 10 == 1 {
                // Zero width and height: every output pixel reads the corner's cell.
                let (x, y) = (x0.abs() % 50.0 + 5.5, y0.abs() % 50.0 + 5.0);
                PxBox::new(x, y, x, y)
            } else {
                PxBox::new(x0, y0, x0 + corner().abs() / 2.0 + 0.3, y0 + corner().abs() / 3.0 + 0.3)
            };
            let mask = PxBox::new(corner(), corner(), corner() + 20.0, corner() + 20.0);
            let out = [8, 32, 125][case % 3];
            let channels = 1 + case % 3;
            let mut dst = vec![f32::NAN; out * out * channels];
            img.crop_into(&b, out, channels, &mut dst);
            assert_eq!(dst, crop_reference(&img, &b, out, channels), "case {case}: crop");
            img.crop_masked_into(&mask, &b, out, channels, &mut dst);
            let masked = crop_reference(&img.masked_to(&mask), &b, out, channels);
            assert_eq!(dst, masked, "case {case}: masked crop");
        }
    }
}
