//! `scanbench perf scaling`: how the cost of the hot paths grows with beams, scene size
//! (segments), walking people and tracks. Each point is the median over repeated samples of the
//! per-call wall time; the growth is read from the log-log slope between the smallest and the
//! largest size.

use crate::experiment::petra_bootstrap::report::{csv_of, write_atomic};
use crate::font::{FONT, draw_legend, render_png};
use plotters::prelude::*;
use rand::{RngExt, SeedableRng, rngs::StdRng};
use scanbench_detectors::pallet::{PalletTracker, PxBox, ScoredBox, TrackerConfig};
use scanbench_sim::agents::{Crowd, Motion, Person, PersonSpec};
use scanbench_sim::cast::fast::FastCaster;
use scanbench_sim::cast::{BeamTable, Caster};
use scanbench_sim::plane::{Disc, PlanarScene, Segment};
use scanbench_types::{HitKind, Point2, Pose2};
use serde::Serialize;
use std::fmt::Write as _;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// One measured point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScalingRow {
    /// What grows.
    pub dimension: String,
    /// Its size.
    pub n: usize,
    /// Median wall time of one call, microseconds.
    pub median_us: f64,
    /// Samples taken.
    pub samples: usize,
}

/// Median per-call time of `f`, microseconds: `samples` samples of enough calls to last about
/// `target_ms` each.
fn median_us(samples: usize, target_ms: f64, mut f: impl FnMut()) -> f64 {
    for _ in 0..3 {
        f();
    }
    let t = Instant::now();
    f();
    let one = t.elapsed().as_secs_f64().max(1e-9);
    let calls = ((target_ms / 1e3 / one).ceil() as usize).clamp(1, 100_000);
    let mut per_call: Vec<f64> = (0..samples)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..calls {
                f();
            }
            t.elapsed().as_secs_f64() * 1e6 / calls as f64
        })
        .collect();
    per_call.sort_by(f64::total_cmp);
    per_call[per_call.len() / 2]
}

fn box_segments(lo: Point2, hi: Point2, label: HitKind) -> Vec<Segment> {
    let c = [lo, Point2::new(hi.x, lo.y), hi, Point2::new(lo.x, hi.y)];
    (0..4)
        .map(|k| Segment { a: c[k], b: c[(k + 1) % 4], two_sided: true, label, material: 0 })
        .collect()
}

/// A 20 m × 20 m hall with `boxes` random obstacles (4 segments each) and 8 leg discs.
fn hall(boxes: usize, seed: u64) -> PlanarScene {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut segments = box_segments(Point2::new(0.0, 0.0), Point2::new(20.0, 20.0), HitKind::Wall);
    for _ in 0..boxes {
        let c = Point2::new(rng.random_range(1.0..19.0), rng.random_range(1.0..19.0));
        if c.dist(Point2::new(10.0, 10.0)) < 1.0 {
            continue;
        }
        let h = Point2::new(rng.random_range(0.05..0.4), rng.random_range(0.05..0.4));
        segments.extend(box_segments(c - h, c + h, HitKind::Furniture));
    }
    let discs = (0..8)
        .map(|k| Disc {
            center: Point2::new(11.0 + 0.3 * k as f64, 9.0 + 0.2 * k as f64),
            radius_m: 0.06,
            label: HitKind::LeftLeg { person: k },
            material: 0,
        })
        .collect();
    PlanarScene { segments, discs }
}

fn scan_cost(scene: &PlanarScene, beams: usize, samples: usize) -> f64 {
    let mut caster = FastCaster::with_scene(scene);
    let fov = 240f64.to_radians();
    let table = BeamTable::new(-fov / 2.0, fov / (beams - 1) as f64, beams);
    let mut out = Vec::new();
    let pose = Pose2::new(10.0, 10.0, 0.3);
    median_us(samples, 5.0, || {
        caster.cast_scan(black_box(pose), &table, 30.0, &mut out);
    })
}

/// Benchmark fixture: an empty 20 m × 20 m hall and `n` (≤ 100) people on a 1.8 m grid in
/// it, each wandering between random goals of the hall.
pub fn hall_crowd(n: usize) -> (PlanarScene, Crowd) {
    let scene = PlanarScene {
        segments: box_segments(Point2::new(0.0, 0.0), Point2::new(20.0, 20.0), HitKind::Wall),
        discs: Vec::new(),
    };
    let room = vec![
        Point2::new(0.0, 0.0),
        Point2::new(20.0, 0.0),
        Point2::new(20.0, 20.0),
        Point2::new(0.0, 20.0),
    ];
    let people = (0..n)
        .map(|k| {
            let pose = Pose2::new(1.0 + 1.8 * (k % 10) as f64, 1.0 + 1.8 * (k / 10) as f64, 0.0);
            let motion =
                Motion::RandomGoals { room: room.clone(), min_pause_s: 0.5, max_pause_s: 2.0 };
            Person::from_spec(PersonSpec::new(k as u32 + 1, pose, motion), 7 + k as u64)
                .expect("person")
        })
        .collect();
    (scene, Crowd::new(people).expect("crowd"))
}

/// Benchmark fixture: `n` (≤ 100) pallet-sized detection boxes on a 24 px grid.
pub fn grid_boxes(n: usize) -> Vec<ScoredBox> {
    (0..n)
        .map(|k| ScoredBox {
            bbox: PxBox::from_center(
                12.0 + 24.0 * (k % 10) as f64,
                12.0 + 24.0 * (k / 10) as f64,
                20.0,
                8.0,
            ),
            score: 0.9,
        })
        .collect()
}

fn crowd_cost(n: usize, samples: usize) -> f64 {
    let (scene, mut crowd) = hall_crowd(n);
    median_us(samples, 5.0, || crowd.step(0.1, &scene, None).expect("crowd step"))
}

fn tracker_cost(n: usize, samples: usize) -> f64 {
    let boxes = grid_boxes(n);
    let mut tracker = PalletTracker::new(TrackerConfig::default());
    tracker.step(&boxes);
    median_us(samples, 5.0, || {
        tracker.step(black_box(&boxes));
    })
}

/// Log-log slope between the first and last point of a dimension.
pub fn slope(rows: &[&ScalingRow]) -> Option<f64> {
    let (a, b) = (rows.first()?, rows.last()?);
    (b.n > a.n && a.median_us > 0.0 && b.median_us > 0.0)
        .then(|| (b.median_us / a.median_us).ln() / (b.n as f64 / a.n as f64).ln())
}

/// Words for a log-log slope.
pub fn growth(slope: f64) -> &'static str {
    match slope {
        s if s < 0.3 => "about constant or logarithmic",
        s if s < 0.75 => "sublinear",
        s if s <= 1.25 => "linear",
        s if s <= 1.75 => "worse than linear (about n^1.5)",
        _ => "quadratic or worse",
    }
}

/// Measures every dimension (`quick`: fewer samples and sizes).
pub fn measure(quick: bool) -> Vec<ScalingRow> {
    let samples = if quick { 5 } else { 15 };
    let mut rows = Vec::new();
    let mut push = |dimension: &str, n: usize, median_us: f64| {
        rows.push(ScalingRow { dimension: dimension.into(), n, median_us, samples });
    };
    let base = hall(120, 1);
    let beams: &[usize] =
        if quick { &[180, 720, 2880] } else { &[180, 360, 720, 1440, 2880, 5760] };
    for &b in beams {
        push("beams (fast caster, 480 segments)", b, scan_cost(&base, b, samples));
    }
    let boxes: &[usize] = if quick { &[25, 250, 2500] } else { &[25, 100, 250, 1000, 2500, 10000] };
    for &k in boxes {
        let scene = hall(k, 2);
        push(
            "segments (fast caster, 720 beams)",
            scene.segments.len(),
            scan_cost(&scene, 720, samples),
        );
    }
    let people: &[usize] = if quick { &[1, 10, 100] } else { &[1, 5, 10, 25, 50, 100] };
    for &n in people {
        push("people (crowd step, 0.1 s)", n, crowd_cost(n, samples));
    }
    let tracks: &[usize] = if quick { &[1, 10, 50] } else { &[1, 5, 10, 25, 50] };
    for &n in tracks {
        push("tracks (pallet tracker step)", n, tracker_cost(n, samples));
    }
    rows
}

/// Writes `scaling.csv`, `scaling.png` and `scaling.md` into `out`.
pub fn write(rows: &[ScalingRow], out: &Path, header: &str) -> anyhow::Result<()> {
    std::fs::create_dir_all(out)?;
    write_atomic(&out.join("scaling.csv"), &csv_of(rows)?)?;
    let dims: Vec<String> = rows.iter().fold(Vec::new(), |mut v, r| {
        if !v.contains(&r.dimension) {
            v.push(r.dimension.clone());
        }
        v
    });
    plot(rows, &dims, &out.join("scaling.png"))?;
    let mut s = String::new();
    let _ = writeln!(s, "# Scaling (`scanbench perf scaling`)\n\n{header}\n");
    let _ = writeln!(s, "![scaling](scaling.png)\n");
    let _ =
        writeln!(s, "| dimension | n | median per call | per item |\n| --- | ---: | ---: | ---: |");
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.1} µs | {:.1} ns |",
            r.dimension,
            r.n,
            r.median_us,
            1e3 * r.median_us / r.n as f64
        );
    }
    let _ = writeln!(
        s,
        "\n| dimension | log-log slope, smallest → largest | growth |\n| --- | ---: | --- |"
    );
    for d in &dims {
        let pts: Vec<&ScalingRow> = rows.iter().filter(|r| &r.dimension == d).collect();
        if let Some(k) = slope(&pts) {
            let _ = writeln!(s, "| {d} | {k:.2} | {} |", growth(k));
        }
    }
    write_atomic(&out.join("scaling.md"), s.as_bytes())
}

fn plot(rows: &[ScalingRow], dims: &[String], file: &Path) -> anyhow::Result<()> {
    render_png(file, (720, 440), |root| {
        root.fill(&WHITE)?;
        let (xmax, ymin, ymax) =
            rows.iter().fold((1.0f64, f64::INFINITY, 0.0f64), |(x, lo, hi), r| {
                (x.max(r.n as f64), lo.min(r.median_us), hi.max(r.median_us))
            });
        let mut chart = ChartBuilder::on(root)
            .caption("Cost per call against size (log-log)", (FONT, 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (1.0..xmax * 1.5).log_scale(),
                ((ymin * 0.7).max(1e-3)..ymax * 1.5).log_scale(),
            )?;
        chart
            .configure_mesh()
            .x_desc("n")
            .y_desc("median µs per call")
            .label_style((FONT, 12))
            .draw()?;
        for (k, d) in dims.iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| &r.dimension == d)
                .map(|r| (r.n as f64, r.median_us))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))?
                .label(d.clone())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2))
                });
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(n: usize, us: f64) -> ScalingRow {
        ScalingRow { dimension: "d".into(), n, median_us: us, samples: 1 }
    }

    #[test]
    fn slopes_classify_growth() {
        let lin = [row(10, 1.0), row(1000, 100.0)];
        let k = slope(&lin.iter().collect::<Vec<_>>()).unwrap();
        assert!((k - 1.0).abs() < 1e-12 && growth(k) == "linear");
        let quad = [row(10, 1.0), row(100, 100.0)];
        assert_eq!(growth(slope(&quad.iter().collect::<Vec<_>>()).unwrap()), "quadratic or worse");
        let flat = [row(10, 5.0), row(1000, 6.0)];
        assert_eq!(
            growth(slope(&flat.iter().collect::<Vec<_>>()).unwrap()),
            "about constant or logarithmic"
        );
        assert_eq!(slope(&[&row(10, 1.0)]), None);
    }

    #[test]
    fn quick_measurement_covers_every_dimension() {
        let rows = measure(true);
        for d in ["beams", "segments", "people", "tracks"] {
            let n = rows.iter().filter(|r| r.dimension.starts_with(d)).count();
            assert!(n >= 3, "{d}: {n} points");
        }
        assert!(rows.iter().all(|r| r.median_us.is_finite() && r.median_us > 0.0));
    }
}
