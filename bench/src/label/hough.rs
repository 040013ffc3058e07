//! Wall-line erasure for KIO labels, after PeTra's `remove_lines` (OpenCV `Canny` then
//! `HoughLinesP(rho 1 px, theta π/360, threshold 15, minLineLength 10, maxLineGap 5)`, each line
//! drawn over the label in black, 10 px thick, anti-aliased).
//!
//! This is a deterministic version of that probabilistic transform: the label pixels vote
//! (a label map is already a thin set of points, so no edge detector runs first); the strongest
//! bin with at least `threshold_votes` votes is taken, its voters are sorted along the line and
//! split where consecutive voters are more than `max_line_gap_px` apart; the longest run, if at
//! least `min_line_length_px` long, is a line, and every label pixel within
//! `erase_half_width_px` of it is erased (5.5 px: the 10 px stroke plus its anti-aliased rim,
//! which leaves those pixels below 255 in the original). Repeats until no bin qualifies.

use scanbench_detectors::petra::GridMap;

/// Hough parameters, pixels and radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoughConfig {
    /// Distance resolution, pixels.
    pub rho_px: f64,
    /// Angle resolution, radians.
    pub theta_step_rad: f64,
    /// Votes a line needs.
    pub threshold_votes: usize,
    /// Shortest line, pixels.
    pub min_line_length_px: f64,
    /// Largest gap inside a line, pixels.
    pub max_line_gap_px: f64,
    /// Label pixels this close to a line are erased, pixels.
    pub erase_half_width_px: f64,
}

impl Default for HoughConfig {
    fn default() -> Self {
        Self {
            rho_px: 1.0,
            theta_step_rad: std::f64::consts::PI / 360.0,
            threshold_votes: 15,
            min_line_length_px: 10.0,
            max_line_gap_px: 5.0,
            erase_half_width_px: 5.5,
        }
    }
}

/// A line segment found and erased, pixel coordinates `(row, col)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineSegment {
    /// One end.
    pub start: (f64, f64),
    /// The other end.
    pub end: (f64, f64),
}

/// Erases the lines of `map` (non-zero = label pixel) and returns them, strongest first.
pub fn erase_lines(map: &mut GridMap, cfg: &HoughConfig) -> Vec<LineSegment> {
    let n = map.size_px;
    let mut pts: Vec<(f64, f64)> = (0..n * n)
        .filter(|&i| map.cells[i] != 0.0)
        .map(|i| ((i / n) as f64, (i % n) as f64))
        .collect();
    if !(cfg.rho_px > 0.0 && cfg.theta_step_rad > 0.0) {
        return Vec::new();
    }
    let n_theta = (std::f64::consts::PI / cfg.theta_step_rad).ceil() as usize;
    let trig: Vec<(f64, f64)> = (0..n_theta)
        .map(|t| (t as f64 * cfg.theta_step_rad).sin_cos())
        .map(|(s, c)| (c, s))
        .collect();
    let max_rho = (2.0f64).sqrt() * n as f64 + 1.0;
    let n_rho = (2.0 * max_rho / cfg.rho_px).ceil() as usize + 1;
    let bin = |p: (f64, f64), (c, s): (f64, f64)| {
        (((p.1 * c + p.0 * s + max_rho) / cfg.rho_px).round() as usize).min(n_rho - 1)
    };
    let mut banned = vec![false; n_theta * n_rho];
    let mut lines = Vec::new();
    let mut acc = vec![0usize; n_theta * n_rho];
    while pts.len() >= cfg.threshold_votes.max(2) {
        acc.iter_mut().for_each(|a| *a = 0);
        for &p in &pts {
            for (t, &cs) in trig.iter().enumerate() {
                acc[t * n_rho + bin(p, cs)] += 1;
            }
        }
        let best = (0..acc.len()).filter(|&k| !banned[k]).fold(None, |b: Option<usize>, k| {
            if b.is_none_or(|b| acc[k] > acc[b]) { Some(k) } else { b }
        });
        let Some(best) = best.filter(|&k| acc[k] >= cfg.threshold_votes) else { break };
        let (c, s) = trig[best / n_rho];
        let mut along: Vec<(f64, (f64, f64))> = pts
            .iter()
            .filter(|&&p| bin(p, (c, s)) == best % n_rho)
            .map(|&p| (p.0 * c - p.1 * s, p))
            .collect();
        along.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut run_start, mut best_run) = (0, (0, 0));
        for k in 1..=along.len() {
            if k == along.len() || along[k].0 - along[k - 1].0 > cfg.max_line_gap_px {
                let len = along[k - 1].0 - along[run_start].0;
                if len > along[best_run.1].0 - along[best_run.0].0 {
                    best_run = (run_start, k - 1);
                }
                run_start = k;
            }
        }
        let (a, b) = (along[best_run.0].1, along[best_run.1].1);
        if along[best_run.1].0 - along[best_run.0].0 < cfg.min_line_length_px {
            banned[best] = true;
            continue;
        }
        let seg = LineSegment { start: a, end: b };
        let w = cfg.erase_half_width_px;
        pts.retain(|&p| distance_to_segment(p, &seg) > w);
        for i in 0..n * n {
            let p = ((i / n) as f64, (i % n) as f64);
            if map.cells[i] != 0.0 && distance_to_segment(p, &seg) <= w {
                map.cells[i] = 0.0;
            }
        }
        lines.push(seg);
    }
    lines
}

fn distance_to_segment(p: (f64, f64), s: &LineSegment) -> f64 {
    let (dx, dy) = (s.end.0 - s.start.0, s.end.1 - s.start.1);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p.0 - s.start.0) * dx + (p.1 - s.start.1) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.0 - s.start.0 - t * dx).hypot(p.1 - s.start.1 - t * dy)
}
