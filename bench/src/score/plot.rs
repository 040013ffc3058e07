//! PNG plots of scores: per-recording bars like the PeTra paper's Figures 4-5, and
//! precision-recall curves.

use super::error::{Result, ScoreError};
use super::petra::PetraReport;
use super::pr::PrCurve;
use crate::font::{FONT, draw_legend, render_png};
use plotters::prelude::*;
use std::path::Path;

fn plot_err(path: &Path, e: impl std::fmt::Display) -> ScoreError {
    ScoreError::Io { path: path.to_path_buf(), source: std::io::Error::other(e.to_string()) }
}

/// The paper's colours: actual (blue), correct (orange), not detected (grey), wrong (yellow).
const BAR_SERIES: [(&str, RGBColor); 4] = [
    ("Actual people", RGBColor(68, 114, 196)),
    ("People correctly detected", RGBColor(237, 125, 49)),
    ("People not detected", RGBColor(165, 165, 165)),
    ("People wrongly detected", RGBColor(255, 192, 0)),
];

/// Per-recording grouped bars (actual, correct, not detected, wrong), as Figures 4-5.
pub fn petra_recordings_png(report: &PetraReport, title: &str, path: &Path) -> Result<()> {
    let n = report.recordings.len().max(1);
    let y_max =
        report.recordings.iter().map(|r| r.present.max(r.detected)).max().unwrap_or(0).max(1)
            as f64
            + 0.5;
    let width = (120 + 48 * n as u32).max(480);
    render_png(path, (width, 420), |root| {
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 20))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(0.0..n as f64, 0.0..y_max)
            .map_err(|e| plot_err(path, e))?;
        let names: Vec<String> = report.recordings.iter().map(|r| r.name.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&|x| {
                let i = x.floor() as usize;
                names.get(i).cloned().unwrap_or_default()
            })
            .x_label_style((FONT, 12))
            .y_label_style((FONT, 12))
            .y_desc("people")
            .draw()
            .map_err(|e| plot_err(path, e))?;
        for (s, (label, colour)) in BAR_SERIES.iter().enumerate() {
            let bars = report.recordings.iter().enumerate().map(|(i, r)| {
                let v = [r.present, r.correct, r.not_detected, r.wrong][s] as f64;
                let x0 = i as f64 + 0.1 + 0.2 * s as f64;
                Rectangle::new([(x0, 0.0), (x0 + 0.2, v)], colour.filled())
            });
            chart.draw_series(bars).map_err(|e| plot_err(path, e))?.label(*label).legend(
                move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled()),
            );
        }
        draw_legend(&mut chart, SeriesLabelPosition::MiddleRight).map_err(|e| plot_err(path, e))?;
        Ok(())
    })
    .map_err(|e| plot_err(path, format!("{e:#}")))
}

/// Precision (y) against recall (x) for each named curve.
pub fn pr_curves_png(curves: &[(&str, &PrCurve)], title: &str, path: &Path) -> Result<()> {
    render_png(path, (560, 480), |root| {
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 20))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(0.0..1.0, 0.0..1.02)
            .map_err(|e| plot_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc("recall")
            .y_desc("precision")
            .label_style((FONT, 12))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        for (k, (name, curve)) in curves.iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            let mut pts: Vec<(f64, f64)> = Vec::with_capacity(curve.points.len() + 1);
            if let Some(first) = curve.points.first() {
                pts.push((0.0, first.precision));
            }
            pts.extend(curve.points.iter().map(|p| (p.recall, p.precision)));
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
                .map_err(|e| plot_err(path, e))?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2))
                });
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerLeft).map_err(|e| plot_err(path, e))?;
        Ok(())
    })
    .map_err(|e| plot_err(path, format!("{e:#}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::score::petra::{PetraConfig, PetraRecording, score_petra};
    use scanbench_types::Point2;

    #[test]
    fn plots_write_pngs() {
        let dir = std::env::temp_dir().join(format!("scanbench-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let recs = vec![
            PetraRecording {
                name: "1".into(),
                people: vec![Point2::new(1.0, 0.0)],
                detections: vec![Point2::new(1.1, 0.0), Point2::new(2.0, 0.0)],
            },
            PetraRecording { name: "18".into(), ..Default::default() },
        ];
        let report = score_petra(&recs, &PetraConfig::default()).unwrap();
        let bars = dir.join("bars.png");
        petra_recordings_png(&report, "test", &bars).unwrap();
        let img = image::open(&bars).unwrap();
        assert_eq!((img.width(), img.height()), (480, 420));
        let curve = PrCurve::from_outcomes(
            vec![(0.9, crate::score::pr::Outcome::Tp), (0.5, crate::score::pr::Outcome::Fp)],
            2,
        );
        let pr = dir.join("pr.png");
        pr_curves_png(&[("r = 0.3 m", &curve)], "PR", &pr).unwrap();
        assert!(image::open(&pr).is_ok());
    }
}
