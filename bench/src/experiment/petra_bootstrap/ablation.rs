//! Why the KIO-trained CNN is what it is: the KIO tag error (0, 15, 30, 60 cm mean) and the
//! number of tags (2 as KIO has, or one per person) against the MCC of the resulting CNN on the
//! corridor evaluation.
//!
//! The error sweep labels `petra_v1` (1-2 people, so two tags cover everyone); the tag sweep
//! labels `petra_v2` scenes (2-4 people), where two tags leave people unlabelled. Both use the
//! same per-person RTLS error field, scaled (see [`FrameData::scaled_tags`]).

use super::data::{FrameData, RecordingData};
use super::evaluate::{EvalConfig, evaluate};
use super::labels::SparseMaps;
use super::preset::PresetConfig;
use super::report::{KpiRow, csv_of, fmt, write_atomic};
use super::run::cnn_detector;
use super::train::train_cnn;
use crate::font::{FONT, draw_legend, render_png};
use crate::label::{KioConfig, kio_labels};
use plotters::prelude::*;
use scanbench_detectors::petra::OccupancyConfig;
use scanbench_sim::scenario::derive_seed;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// One ablation variant's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct AblationRow {
    /// Which sweep (`tag_error` or `tags`).
    pub sweep: String,
    /// Mean RTLS error of the variant, metres.
    pub mean_error_m: f64,
    /// Tags: 2, or `all`.
    pub tags: String,
    /// Label pairs kept by the KIO rule.
    pub pairs: usize,
    /// Share of label pixels.
    pub label_fraction: f64,
    /// Corridor MCC.
    pub mcc: Option<f64>,
    /// Corridor false positives (PeTra protocol).
    pub fp: u64,
    /// Corridor true positives.
    pub tp: u64,
    /// Corridor AP at 0.3 m.
    pub ap_03: Option<f64>,
}

fn kio_variant(
    recordings: &[RecordingData],
    geo: &OccupancyConfig,
    error_scale: f64,
    max_tags: usize,
) -> anyhow::Result<SparseMaps> {
    let cfg = KioConfig { max_tags: usize::MAX, ..KioConfig::default() };
    let mut set = SparseMaps::new(geo.size_px);
    for f in recordings.iter().flat_map(|r| &r.frames) {
        let f: &FrameData = f;
        let tags = f.scaled_tags(error_scale, max_tags);
        if let Some(label) = kio_labels(&f.robot.scan, &tags, geo, &cfg)? {
            set.push(&geo.rasterise(&f.robot.scan)?, &label)?;
        }
    }
    Ok(set)
}

/// Runs both sweeps for one seed and writes `ablation.csv`, `ablation.md` and `ablation.png`
/// into `dir`.
pub fn run_ablation(
    cfg: &PresetConfig,
    seed: u64,
    v1: &[RecordingData],
    v2: &[RecordingData],
    corridor: &[RecordingData],
    dir: &Path,
    progress: bool,
) -> anyhow::Result<Vec<AblationRow>> {
    let geo = cfg.occupancy;
    let eval_cfg = EvalConfig::default();
    let mut variants: Vec<(&str, &[RecordingData], f64, Option<usize>)> = Vec::new();
    for error_m in [0.0, 0.15, 0.30, 0.60] {
        variants.push(("tag_error", v1, error_m, Some(2)));
    }
    variants.push(("tags", v2, 0.30, Some(2)));
    variants.push(("tags", v2, 0.30, None));
    let mut rows = Vec::new();
    for (k, (sweep, recs, error_m, tags)) in variants.into_iter().enumerate() {
        let set = kio_variant(recs, &geo, error_m / 0.30, tags.unwrap_or(usize::MAX))?;
        let tags_name = tags.map_or("all".to_string(), |t| t.to_string());
        let name = format!("KIO {:.0} cm, {tags_name} tags", 100.0 * error_m);
        let cnn = train_cnn(&name, &set, cfg, derive_seed(seed, 100 + k as u64), progress)?;
        let e = evaluate(&name, &cnn_detector(&cnn, cfg)?, corridor, &eval_cfg)?;
        let r = KpiRow::of(&e);
        if progress {
            eprintln!(
                "ablation {name}: {} pairs, MCC {}, FP {}",
                set.pairs().len(),
                fmt(r.mcc),
                r.fp
            );
        }
        rows.push(AblationRow {
            sweep: sweep.to_string(),
            mean_error_m: error_m,
            tags: tags_name,
            pairs: set.pairs().len(),
            label_fraction: set.label_fraction(),
            mcc: r.mcc,
            fp: r.fp,
            tp: r.tp,
            ap_03: r.ap_03,
        });
    }
    write_atomic(&dir.join("ablation.csv"), &csv_of(&rows)?)?;
    ablation_png(&rows, &dir.join("ablation.png"))?;
    let mut md = String::from(
        "| sweep | set | mean tag error | tags | pairs | label px share | MCC | TP | FP | AP@0.3 |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in &rows {
        let set = if r.sweep == "tags" { "petra_v2 scenes" } else { "petra_v1" };
        let _ = writeln!(
            md,
            "| {} | {set} | {:.2} m | {} | {} | {:.4} | {} | {} | {} | {} |",
            r.sweep,
            r.mean_error_m,
            r.tags,
            r.pairs,
            r.label_fraction,
            fmt(r.mcc),
            r.tp,
            r.fp,
            fmt(r.ap_03)
        );
    }
    write_atomic(&dir.join("ablation.md"), md.as_bytes())?;
    Ok(rows)
}

fn ablation_png(rows: &[AblationRow], path: &Path) -> anyhow::Result<()> {
    render_png(path, (560, 380), |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption("Ablation: KIO tag error vs corridor MCC", (FONT, 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(-0.02..0.62, -1.0..1.0)?;
        chart
            .configure_mesh()
            .x_desc("mean tag error, m")
            .y_desc("MCC")
            .label_style((FONT, 12))
            .draw()?;
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.sweep == "tag_error")
            .filter_map(|r| Some((r.mean_error_m, r.mcc?)))
            .collect();
        let blue = RGBColor(68, 114, 196);
        chart
            .draw_series(LineSeries::new(pts.clone(), blue.stroke_width(2)))?
            .label("petra_v1, 2 tags")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], blue.stroke_width(2)));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, blue.filled())))?;
        let orange = RGBColor(237, 125, 49);
        for r in rows.iter().filter(|r| r.sweep == "tags") {
            if let Some(m) = r.mcc {
                let marker = if r.tags == "all" {
                    TriangleMarker::new((0.30, m), 7, orange.filled()).into_dyn()
                } else {
                    Cross::new((0.30, m), 6, orange.stroke_width(2)).into_dyn()
                };
                chart.draw_series(std::iter::once(marker))?;
            }
        }
        draw_legend(&mut chart, SeriesLabelPosition::MiddleRight)?;
        Ok(())
    })
}
