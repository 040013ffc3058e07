//! A classical geometric leg detector in the style of ROS `leg_detector` (Arras et al., 2007),
//! the baseline PeTra has to beat; its people go through the same pairing and tracker.
//!
//! 1. **Segmentation.** Valid returns (finite, within `[range_min, range_max]` and
//!    `max_range_m`), in beam order, split wherever consecutive points are more than `jump_m`
//!    apart or a beam is invalid.
//! 2. **Features** per segment ([`SegmentFeatures`]): point count; width (first to last point);
//!    an algebraic (Kåsa) circle fit, its radius and RMS residual (circularity); a total
//!    least-squares line fit and its RMS residual divided by the width (straightness: near 0 for
//!    walls, about 0.1 for the half circle a leg shows).
//! 3. **Score**, hand-set logistic: `z = 3 − 60·(width outside [min_width, max_width])
//!    − 40·max(0, |radius − leg_radius| − 0.04) − 200·max(0, circle_rms − 0.01)
//!    − 60·max(0, 0.04 − straightness)` (lengths in metres), `score = 1 / (1 + e^−z)`.
//!    Segments with fewer than `min_points` points or a degenerate circle fit score 0. A
//!    segment scoring at least `min_score` is a leg at its points' centroid (as PeTra's legs,
//!    on the visible surface).
//! 4. **Pairing** with PeTra's rule ([`super::pair_legs`]).

use super::error::{PetraError, Result, require_positive};
use super::pairing::{LegEstimate, PairingConfig, PeopleFrame, pair_legs};
use nalgebra::{Matrix3, Vector3};
use scanbench_types::{LaserScan, Point2};
use serde::{Deserialize, Serialize};

/// Baseline parameters (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BaselineConfig {
    /// Consecutive points farther apart than this start a new segment, metres.
    pub jump_m: f64,
    /// Returns beyond this are ignored, metres (PeTra's window: 5.12).
    pub max_range_m: f64,
    /// Fewer points: not a leg.
    pub min_points: usize,
    /// Narrowest leg segment, metres.
    pub min_width_m: f64,
    /// Widest leg segment, metres.
    pub max_width_m: f64,
    /// Typical leg radius, metres.
    pub leg_radius_m: f64,
    /// Segments scoring at least this are legs.
    pub min_score: f32,
    /// Leg pairing.
    pub pairing: PairingConfig,
}

impl Default for BaselineConfig {
    fn default() -> Self {
        Self {
            jump_m: 0.10,
            max_range_m: 5.12,
            min_points: 3,
            min_width_m: 0.03,
            max_width_m: 0.25,
            leg_radius_m: 0.06,
            min_score: 0.5,
            pairing: PairingConfig::corrected(),
        }
    }
}

/// Geometric features of one segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentFeatures {
    /// Number of points.
    pub n_points: usize,
    /// Distance between the first and last point, metres.
    pub width_m: f64,
    /// Radius of the fitted circle, metres (`inf` when the fit is degenerate).
    pub circle_radius_m: f64,
    /// RMS distance of the points to that circle, metres.
    pub circle_rms_m: f64,
    /// RMS distance to the best line divided by the width (0 for a straight segment).
    pub straightness: f64,
}

/// One segment of the scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// First beam index.
    pub first_beam: usize,
    /// Last beam index (inclusive).
    pub last_beam: usize,
    /// Centroid of its points, laser frame, metres.
    pub centroid: Point2,
    /// Its features.
    pub features: SegmentFeatures,
    /// Leg score in [0, 1].
    pub score: f32,
}

/// The geometric leg detector.
#[derive(Debug, Clone)]
pub struct GeometricLegDetector {
    cfg: BaselineConfig,
}

impl GeometricLegDetector {
    /// A detector; errors on non-positive lengths or an empty width window.
    pub fn new(cfg: BaselineConfig) -> Result<Self> {
        require_positive("jump_m", cfg.jump_m)?;
        require_positive("max_range_m", cfg.max_range_m)?;
        require_positive("leg_radius_m", cfg.leg_radius_m)?;
        require_positive("max_width_m", cfg.max_width_m)?;
        if !(cfg.min_width_m >= 0.0 && cfg.min_width_m < cfg.max_width_m) {
            return Err(PetraError::InvalidConfig {
                field: "min_width_m",
                reason: format!("must be in [0, max_width_m), got {}", cfg.min_width_m),
            });
        }
        Ok(Self { cfg })
    }

    /// The segments of a scan with their features and scores.
    pub fn segments(&self, scan: &LaserScan) -> Vec<Segment> {
        let mut out = Vec::new();
        let mut current: Vec<(usize, Point2)> = Vec::new();
        for i in 0..scan.ranges.len() {
            let r = scan.ranges[i];
            let valid = r.is_finite()
                && r >= scan.range_min
                && r <= scan.range_max
                && (r as f64) <= self.cfg.max_range_m;
            let p = valid.then(|| {
                let a = scan.beam_angle(i);
                Point2::new(r as f64 * a.cos(), r as f64 * a.sin())
            });
            let breaks = match (p, current.last()) {
                (Some(p), Some(&(_, q))) => p.dist(q) > self.cfg.jump_m,
                (None, _) => true,
                (Some(_), None) => false,
            };
            if breaks && !current.is_empty() {
                out.push(self.segment(&current));
                current.clear();
            }
            if let Some(p) = p {
                current.push((i, p));
            }
        }
        if !current.is_empty() {
            out.push(self.segment(&current));
        }
        out
    }

    fn segment(&self, pts: &[(usize, Point2)]) -> Segment {
        let points: Vec<Point2> = pts.iter().map(|&(_, p)| p).collect();
        let features = features(&points);
        Segment {
            first_beam: pts[0].0,
            last_beam: pts[pts.len() - 1].0,
            centroid: mean(&points),
            score: self.score(&features),
            features,
        }
    }

    fn score(&self, f: &SegmentFeatures) -> f32 {
        if f.n_points < self.cfg.min_points.max(3) || !f.circle_radius_m.is_finite() {
            return 0.0;
        }
        let c = &self.cfg;
        let width_out = (f.width_m - c.max_width_m).max(0.0) + (c.min_width_m - f.width_m).max(0.0);
        let z = 3.0
            - 60.0 * width_out
            - 40.0 * ((f.circle_radius_m - c.leg_radius_m).abs() - 0.04).max(0.0)
            - 200.0 * (f.circle_rms_m - 0.01).max(0.0)
            - 60.0 * (0.04 - f.straightness).max(0.0);
        (1.0 / (1.0 + (-z).exp())) as f32
    }

    /// Legs and people (laser frame) of a scan.
    pub fn detect(&self, scan: &LaserScan) -> PeopleFrame {
        let legs = self
            .segments(scan)
            .into_iter()
            .filter(|s| s.score >= self.cfg.min_score)
            .map(|s| LegEstimate {
                position: s.centroid,
                score: s.score,
                area_px: s.features.n_points,
            })
            .collect();
        pair_legs(legs, &self.cfg.pairing)
    }
}

fn mean(points: &[Point2]) -> Point2 {
    let s = points.iter().fold(Point2::default(), |a, &p| a + p);
    s * (1.0 / points.len() as f64)
}

/// The features of a non-empty point list.
pub(crate) fn features(points: &[Point2]) -> SegmentFeatures {
    let n = points.len();
    let width_m = points[0].dist(points[n - 1]);
    let c = mean(points);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in points {
        let d = *p - c;
        sxx += d.x * d.x;
        syy += d.y * d.y;
        sxy += d.x * d.y;
    }
    let (sxx, syy, sxy) = (sxx / n as f64, syy / n as f64, sxy / n as f64);
    let lambda_min = 0.5 * (sxx + syy) - (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
    let line_rms = lambda_min.max(0.0).sqrt();
    let straightness = if width_m > 0.0 { line_rms / width_m } else { 0.0 };
    let (circle_radius_m, circle_rms_m) = fit_circle(points, c);
    SegmentFeatures { n_points: n, width_m, circle_radius_m, circle_rms_m, straightness }
}

/// Kåsa fit of `x² + y² + D x + E y + F = 0` on points centred at `c`: `(radius, rms)`,
/// `(inf, inf)` when degenerate (fewer than 3 points or collinear).
fn fit_circle(points: &[Point2], c: Point2) -> (f64, f64) {
    if points.len() < 3 {
        return (f64::INFINITY, f64::INFINITY);
    }
    let mut a = Matrix3::<f64>::zeros();
    let mut b = Vector3::<f64>::zeros();
    for p in points {
        let d = *p - c;
        let row = Vector3::new(d.x, d.y, 1.0);
        let rhs = -(d.x * d.x + d.y * d.y);
        a += row * row.transpose();
        b += row * rhs;
    }
    let scale = a.abs().max();
    if scale <= 0.0 || a.determinant().abs() < 1e-18 * scale.powi(3) {
        return (f64::INFINITY, f64::INFINITY);
    }
    let Some(sol) = a.lu().solve(&b) else {
        return (f64::INFINITY, f64::INFINITY);
    };
    let centre = Point2::new(-sol[0] / 2.0, -sol[1] / 2.0);
    let r2 = centre.x * centre.x + centre.y * centre.y - sol[2];
    if r2 <= 0.0 || !r2.is_finite() {
        return (f64::INFINITY, f64::INFINITY);
    }
    let r = r2.sqrt();
    let ss: f64 = points.iter().map(|p| ((*p - c).dist(centre) - r).powi(2)).sum();
    (r, (ss / points.len() as f64).sqrt())
}
