//! Region proposals: boxes around runs of neighbouring scan segments that could be a pallet's
//! face. The scan is cut into segments where consecutive returns are more than
//! `gap_m` apart; every run of up to `max_segments` consecutive segments spanning at most
//! `max_span_m` becomes a box (padded, and at least `min_size_px` square).

use super::boxes::PxBox;
use super::image::ImageConfig;
use scanbench_types::{LaserScan, Point2};
use serde::{Deserialize, Serialize};

/// Proposal parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProposalConfig {
    /// Consecutive returns farther apart than this start a new segment, metres.
    pub gap_m: f64,
    /// Longest run of segments, first to last point, metres (a 1200 mm face seen obliquely).
    pub max_span_m: f64,
    /// Most segments in one run (a face is 3 blocks, slots may split or join them).
    pub max_segments: usize,
    /// Fewest returns in a run.
    pub min_points: usize,
    /// Padding around the points, pixels.
    pub pad_px: f64,
    /// Smallest box side, pixels.
    pub min_size_px: f64,
}

impl Default for ProposalConfig {
    fn default() -> Self {
        Self {
            gap_m: 0.15,
            max_span_m: 1.5,
            max_segments: 6,
            min_points: 3,
            pad_px: 3.0,
            min_size_px: 10.0,
        }
    }
}

/// The laser-frame returns of a scan inside the image window, in beam order.
pub fn window_points(scan: &LaserScan, img: &ImageConfig) -> Vec<Point2> {
    scan.points().map(|(_, p)| p).filter(|&p| img.pixel_of(p).is_some()).collect()
}

/// Proposals for a scan (deduplicated: a box within IoU 0.95 of an earlier one is dropped).
pub fn propose(scan: &LaserScan, img: &ImageConfig, cfg: &ProposalConfig) -> Vec<PxBox> {
    let points = window_points(scan, img);
    let mut segments: Vec<(usize, usize)> = Vec::new();
    for (i, p) in points.iter().enumerate() {
        match segments.last_mut() {
            Some((_, end)) if points[*end].dist(*p) <= cfg.gap_m => *end = i,
            _ => segments.push((i, i)),
        }
    }
    let mut boxes: Vec<PxBox> = Vec::new();
    for a in 0..segments.len() {
        for b in a..segments.len().min(a + cfg.max_segments) {
            let (first, last) = (segments[a].0, segments[b].1);
            if points[first].dist(points[last]) > cfg.max_span_m {
                break;
            }
            if last + 1 - first < cfg.min_points {
                continue;
            }
            let cells = points[first..=last].iter().map(|&p| img.to_px(p));
            let Some(bx) = PxBox::around_cells(cells, cfg.pad_px) else { continue };
            let bx = bx.at_least(cfg.min_size_px);
            if boxes.iter().all(|o| o.iou(&bx) <= 0.95) {
                boxes.push(bx);
            }
        }
    }
    boxes
}
