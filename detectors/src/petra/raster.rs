//! PeTra's occupancy map: one scan drawn as a square grid, robot at the middle of the top row.
//!
//! A point `(x forward, y left)` in the laser frame goes to `row = floor(x / res)`,
//! `col = size/2 - floor(y / res)` (computed in centimetres, `floor(100 x / (100 res))`, which
//! is how the original divides). Ranges that are NaN, infinite or beyond `size × res` (5.12 m for
//! the paper's 256 px at 2 cm) are dropped, and so is whatever falls outside the map (points
//! behind the laser).
//!
//! [`PetraCompat::original`] reproduces the C++ original bit for bit: beam `i` at
//! `angle_min + angle_increment * (i + 1)` computed in `f32`, sensor limits ignored, and at
//! inference the image z-scored and min-max scaled to 0..255. [`PetraCompat::corrected`] (the
//! default) puts beam `i` at `angle_min + angle_increment * i` in `f64`, drops ranges outside
//! `[range_min, range_max]` as REP-117 asks, and feeds the network the 0/1 image it was trained
//! on.
//!
//! ```
//! use scanbench_detectors::petra::OccupancyConfig;
//! use scanbench_types::Point2;
//! let cfg = OccupancyConfig::petra();
//! assert_eq!(cfg.point_to_pixel(Point2::new(1.0, 0.0)), Some((50, 128)));
//! assert_eq!(cfg.point_to_pixel(Point2::new(-0.1, 0.0)), None); // behind the laser
//! ```

use super::error::{PetraError, Result, require_positive};
use super::grid::GridMap;
use scanbench_types::{LaserScan, Point2};
use serde::{Deserialize, Serialize};

/// Which of the original's quirks to reproduce. [`Default`] is [`PetraCompat::corrected`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PetraCompat {
    /// Beam `i` at `angle_min + angle_increment * (i + 1)` (the original's off-by-one).
    pub beam_index_offset: bool,
    /// Beam angles and points computed in `f32` as the C++ original does (needed to reproduce
    /// its images exactly: a handful of beams land one pixel over in `f64`).
    pub f32_geometry: bool,
    /// Ignore the scan's `range_min` / `range_max` (the original only drops NaN, ±inf and
    /// ranges beyond the map).
    pub ignore_sensor_limits: bool,
    /// Network input z-scored and min-max scaled to 0..255 (the original's inference scaling;
    /// training used 0/1 images). Off: the 0/1 image itself.
    pub inference_scaling: bool,
    /// Pixel → metres at the pixel's corner (`x = res row`, `y = -res (col - size/2)`), as the
    /// original; off: at the pixel's centre.
    pub corner_inverse: bool,
}

impl PetraCompat {
    /// Every quirk of the published PeTra.
    pub const fn original() -> Self {
        Self {
            beam_index_offset: true,
            f32_geometry: true,
            ignore_sensor_limits: true,
            inference_scaling: true,
            corner_inverse: true,
        }
    }
    /// The corrected forms (the default).
    pub const fn corrected() -> Self {
        Self {
            beam_index_offset: false,
            f32_geometry: false,
            ignore_sensor_limits: false,
            inference_scaling: false,
            corner_inverse: false,
        }
    }
}

impl Default for PetraCompat {
    fn default() -> Self {
        Self::corrected()
    }
}

/// Geometry of the occupancy map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OccupancyConfig {
    /// Side of the square map, pixels (even, at least 2).
    pub size_px: usize,
    /// Side of one pixel, metres.
    pub resolution_m: f64,
    /// Which quirks of the original to reproduce.
    pub compat: PetraCompat,
}

impl Default for OccupancyConfig {
    fn default() -> Self {
        Self::petra()
    }
}

impl OccupancyConfig {
    /// The paper's map, 256 × 256 at 2 cm, corrected forms.
    pub const fn petra() -> Self {
        Self { size_px: 256, resolution_m: 0.02, compat: PetraCompat::corrected() }
    }
    /// The paper's map with every quirk of the original (`petra-compatible`).
    pub const fn petra_compatible() -> Self {
        Self { size_px: 256, resolution_m: 0.02, compat: PetraCompat::original() }
    }
    /// A small preset for fast experiments: the same 5.12 m window at 64 × 64, 8 cm.
    pub const fn small() -> Self {
        Self { size_px: 64, resolution_m: 0.08, compat: PetraCompat::corrected() }
    }

    /// Checks the sizes.
    pub fn validate(&self) -> Result<()> {
        require_positive("resolution_m", self.resolution_m)?;
        if self.size_px < 2 || !self.size_px.is_multiple_of(2) || self.size_px > 8192 {
            return Err(PetraError::InvalidConfig {
                field: "size_px",
                reason: format!("must be even and in 2..=8192, got {}", self.size_px),
            });
        }
        Ok(())
    }

    /// Ranges beyond this are dropped: the map's side, metres (5.12 m for the paper's map).
    pub fn max_range_m(&self) -> f64 {
        self.size_px as f64 * self.resolution_m
    }

    fn half(&self) -> i64 {
        (self.size_px / 2) as i64
    }

    fn cell_cm(&self) -> f64 {
        self.resolution_m * 100.0
    }

    /// The laser-frame point of beam `i`, or `None` when PeTra drops that range.
    pub fn beam_point(&self, scan: &LaserScan, i: usize) -> Option<Point2> {
        let r = *scan.ranges.get(i)?;
        if !r.is_finite() || r as f64 > self.max_range_m() {
            return None;
        }
        if !self.compat.ignore_sensor_limits && (r < scan.range_min || r > scan.range_max) {
            return None;
        }
        let step = if self.compat.beam_index_offset { i + 1 } else { i };
        if self.compat.f32_geometry {
            // As the C++ original: float angle, double trigonometry, stored back to float.
            let a = scan.angle_increment * step as f32 + scan.angle_min;
            let x = (r as f64 * (a as f64).cos()) as f32;
            let y = (r as f64 * (a as f64).sin()) as f32;
            Some(Point2::new(x as f64, y as f64))
        } else {
            let a = scan.angle_min as f64 + scan.angle_increment as f64 * step as f64;
            Some(Point2::new(r as f64 * a.cos(), r as f64 * a.sin()))
        }
    }

    /// The `(row, col)` pixel of a laser-frame point, or `None` outside the map.
    pub fn point_to_pixel(&self, p: Point2) -> Option<(usize, usize)> {
        if !p.is_finite() {
            return None;
        }
        let row = ((p.x * 100.0) / self.cell_cm()).floor();
        let col = self.half() as f64 - ((p.y * 100.0) / self.cell_cm()).floor();
        let n = self.size_px as f64;
        (row >= 0.0 && row < n && col >= 0.0 && col < n).then_some((row as usize, col as usize))
    }

    /// The pixel of beam `i`, or `None` when it is dropped or falls outside the map.
    pub fn beam_pixel(&self, scan: &LaserScan, i: usize) -> Option<(usize, usize)> {
        self.beam_point(scan, i).and_then(|p| self.point_to_pixel(p))
    }

    /// The laser-frame point of a (sub-)pixel position: at the pixel's corner with
    /// [`PetraCompat::corner_inverse`] (`x = res row`, `y = -res (col - size/2)`), else at its
    /// centre (`x = res (row + 1/2)`, `y = -res (col - size/2 - 1/2)`).
    pub fn pixel_to_point(&self, row: f64, col: f64) -> Point2 {
        let half = self.half() as f64;
        if self.compat.corner_inverse {
            let cm = self.cell_cm();
            Point2::new(row * cm / 100.0, -((col - half) * cm) / 100.0)
        } else {
            let r = self.resolution_m;
            Point2::new(r * (row + 0.5), -r * (col - half - 0.5))
        }
    }

    /// The 0/1 occupancy map of a scan.
    pub fn rasterise(&self, scan: &LaserScan) -> Result<GridMap> {
        let mut map = GridMap::zeros(self.size_px);
        self.rasterise_into(scan, &mut map)?;
        Ok(map)
    }

    /// [`Self::rasterise`] into an existing map (cleared first, resized if needed).
    pub fn rasterise_into(&self, scan: &LaserScan, map: &mut GridMap) -> Result<()> {
        self.validate()?;
        check_scan(scan)?;
        if map.size_px != self.size_px || map.cells.len() != self.size_px * self.size_px {
            *map = GridMap::zeros(self.size_px);
        } else {
            map.clear();
        }
        for i in 0..scan.ranges.len() {
            if let Some((row, col)) = self.beam_pixel(scan, i) {
                map.cells[row * self.size_px + col] = 1.0;
            }
        }
        Ok(())
    }

    /// What the network is fed for an occupancy map: the 0/1 map itself, or with
    /// [`PetraCompat::inference_scaling`] the original's z-score then min-max to 0..255. A map
    /// with no spread (empty or full) has no z-score (the original divides by zero and feeds
    /// NaN); it is fed as all zeros here.
    pub fn model_input(&self, occupancy: &GridMap) -> GridMap {
        let mut out = occupancy.clone();
        if self.compat.inference_scaling {
            scale_like_original(&mut out.cells);
        }
        out
    }
}

/// Rejects scans whose angles are not finite.
fn check_scan(scan: &LaserScan) -> Result<()> {
    if !scan.angle_min.is_finite() || !scan.angle_increment.is_finite() {
        return Err(PetraError::BadScan {
            stamp_s: scan.stamp_s,
            reason: format!(
                "angle_min {} / angle_increment {} not finite",
                scan.angle_min, scan.angle_increment
            ),
        });
    }
    Ok(())
}

/// `cv::meanStdDev` (population), subtract, divide, then `cv::normalize(.., 0, 255, MINMAX)`.
fn scale_like_original(cells: &mut [f32]) {
    if cells.is_empty() {
        return;
    }
    let n = cells.len() as f64;
    let mean = cells.iter().map(|&v| v as f64).sum::<f64>() / n;
    let var = cells.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
    let std = var.sqrt();
    if std <= 0.0 || !std.is_finite() {
        cells.iter_mut().for_each(|v| *v = 0.0);
        return;
    }
    let z: Vec<f32> = cells.iter().map(|&v| ((v as f64 - mean) / std) as f32).collect();
    let (lo, hi) =
        z.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let scale = 255.0 / (hi as f64 - lo as f64);
    for (c, &v) in cells.iter_mut().zip(&z) {
        *c = ((v as f64 - lo as f64) * scale) as f32;
    }
}
