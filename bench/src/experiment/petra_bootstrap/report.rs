//! The experiment's outputs: CSV tables, PNG plots and a Markdown report, each written
//! atomically (temporary file, then rename) into the output folder.

use super::evaluate::EvalOutcome;
use super::train::TrainedCnn;
use crate::font::{FONT, draw_legend, render_png};
use crate::score::petra::{ConfusionMatrix, PetraKpis};
use crate::score::plot::{petra_recordings_png, pr_curves_png};
use anyhow::Context;
use plotters::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// One detector's headline numbers (a row of `kpis.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct KpiRow {
    /// Detector.
    pub detector: String,
    /// Confusion matrix, PeTra protocol.
    pub tp: u64,
    /// False positives.
    pub fp: u64,
    /// False negatives.
    pub fn_: u64,
    /// True negatives (empty recordings without a detection).
    pub tn: u64,
    /// Sensitivity.
    pub sen: Option<f64>,
    /// Specificity.
    pub spe: Option<f64>,
    /// Precision.
    pub pre: Option<f64>,
    /// Accuracy.
    pub acc: Option<f64>,
    /// MCC.
    pub mcc: Option<f64>,
    /// (MCC + 1) / 2.
    pub mcc_normalised: Option<f64>,
    /// Detection AP at 0.3 m (Hungarian, trapezoid).
    pub ap_03: Option<f64>,
    /// Detection AP at 0.5 m.
    pub ap_05: Option<f64>,
    /// Peak F1 at 0.3 m.
    pub peak_f1_03: Option<f64>,
    /// MOTA.
    pub mota: Option<f64>,
    /// MOTP, metres.
    pub motp_m: Option<f64>,
    /// IDF1.
    pub idf1: Option<f64>,
    /// HOTA.
    pub hota: Option<f64>,
    /// Identity switches.
    pub idsw: u64,
    /// Mean people reported per frame of the empty recordings.
    pub people_per_empty_frame: Option<f64>,
}

impl KpiRow {
    /// The row of an evaluation.
    pub fn of(e: &EvalOutcome) -> Self {
        let c = &e.protocol.confusion;
        let k = &e.protocol.kpis;
        let ap_at = |r: f64| e.ap.iter().find(|a| (a.radius_m - r).abs() < 1e-9);
        let t = &e.tracking.combined;
        Self {
            detector: e.name.clone(),
            tp: c.tp,
            fp: c.fp,
            fn_: c.fn_,
            tn: c.tn,
            sen: k.sen,
            spe: k.spe,
            pre: k.pre,
            acc: k.acc,
            mcc: k.mcc,
            mcc_normalised: k.mcc_normalised,
            ap_03: ap_at(0.3).and_then(|a| a.ap),
            ap_05: ap_at(0.5).and_then(|a| a.ap),
            peak_f1_03: ap_at(0.3).and_then(|a| a.peak_f1),
            mota: t.clear.mota,
            motp_m: t.clear.motp_m,
            idf1: t.identity.idf1,
            hota: t.hota.hota,
            idsw: t.counts.clear.idsw,
            people_per_empty_frame: e.people_per_empty_frame,
        }
    }
}

/// The paper's Tables 1-2 (CNN_KIO, CNN_bootstrapping on the real corridor recordings).
pub fn paper_rows() -> [(&'static str, ConfusionMatrix); 2] {
    [
        ("paper CNN_KIO (Table 1)", ConfusionMatrix { tp: 21, fp: 16, fn_: 21, tn: 4 }),
        ("paper CNN_bootstrapping (Table 2)", ConfusionMatrix { tp: 21, fp: 3, fn_: 21, tn: 8 }),
    ]
}

/// Writes `bytes` to `path` through a temporary file in the same folder.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    scanbench_detectors::nn::write_atomic(path, bytes)
        .with_context(|| format!("writing {}", path.display()))
}

/// Rows read back from a CSV that [`csv_of`] wrote.
pub fn rows_of_csv<T: serde::de::DeserializeOwned>(path: &Path) -> anyhow::Result<Vec<T>> {
    let mut r =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    r.deserialize()
        .collect::<Result<Vec<T>, _>>()
        .with_context(|| format!("{}: malformed rows", path.display()))
}

/// CSV of serialisable rows.
pub fn csv_of<T: Serialize>(rows: &[T]) -> anyhow::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)?;
    }
    w.into_inner().map_err(|e| anyhow::anyhow!("csv: {}", e.error()))
}

/// One row of `training.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrainingRow {
    /// CNN.
    pub cnn: String,
    /// Epoch from 1.
    pub epoch: usize,
    /// Mean training loss (negative Dice).
    pub train_loss: f64,
    /// Training pixel accuracy.
    pub train_accuracy: Option<f64>,
    /// Validation loss.
    pub val_loss: Option<f64>,
    /// Validation pixel accuracy.
    pub val_accuracy: Option<f64>,
    /// Validation Dice.
    pub val_dice: Option<f64>,
}

/// The per-epoch rows of every CNN.
pub fn training_rows(cnns: &[&TrainedCnn]) -> Vec<TrainingRow> {
    cnns.iter()
        .flat_map(|c| {
            c.history.iter().map(|h| TrainingRow {
                cnn: c.name.clone(),
                epoch: h.epoch,
                train_loss: h.train_loss,
                train_accuracy: h.train_accuracy,
                val_loss: h.val_loss,
                val_accuracy: h.val_accuracy,
                val_dice: h.val_dice,
            })
        })
        .collect()
}

/// Validation loss per epoch of every CNN.
pub fn training_png(cnns: &[&TrainedCnn], path: &Path) -> anyhow::Result<()> {
    let epochs = cnns.iter().map(|c| c.history.len()).max().unwrap_or(1).max(1);
    render_png(path, (640, 400), |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption("Training: validation loss (negative Dice) per epoch", (FONT, 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(1.0..epochs as f64, -1.0..0.0)?;
        chart.configure_mesh().x_desc("epoch").y_desc("loss").label_style((FONT, 12)).draw()?;
        for (k, c) in cnns.iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            let pts = c.history.iter().filter_map(|h| h.val_loss.map(|l| (h.epoch as f64, l)));
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(2)))?
                .label(c.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2))
                });
        }
        draw_legend(&mut chart, SeriesLabelPosition::MiddleRight)?;
        Ok(())
    })
}

/// Grouped bars of MCC, AP@0.3 and MOTA per detector.
pub fn kpis_png(rows: &[KpiRow], path: &Path) -> anyhow::Result<()> {
    let n = rows.len().max(1);
    render_png(path, ((160 + 130 * n) as u32, 420), |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption("Corridor evaluation: MCC, AP@0.3 m, MOTA", (FONT, 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(0.0..n as f64, -1.0..1.0)?;
        let names: Vec<String> = rows.iter().map(|r| r.detector.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&|x| names.get(x.floor() as usize).cloned().unwrap_or_default())
            .label_style((FONT, 11))
            .draw()?;
        type Getter = fn(&KpiRow) -> Option<f64>;
        let series: [(&str, RGBColor, Getter); 3] = [
            ("MCC", RGBColor(68, 114, 196), |r| r.mcc),
            ("AP@0.3", RGBColor(237, 125, 49), |r| r.ap_03),
            ("MOTA", RGBColor(112, 173, 71), |r| r.mota),
        ];
        for (s, (label, colour, get)) in series.iter().enumerate() {
            let colour = *colour;
            let bars = rows.iter().enumerate().filter_map(|(i, r)| {
                let v = get(r)?.max(-1.0);
                let x0 = i as f64 + 0.15 + 0.23 * s as f64;
                Some(Rectangle::new([(x0, 0.0), (x0 + 0.23, v)], colour.filled()))
            });
            chart.draw_series(bars)?.label(*label).legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
            });
        }
        draw_legend(&mut chart, SeriesLabelPosition::MiddleRight)?;
        Ok(())
    })
}

/// Writes the per-detector plots: Figures 4-5 style bars and the PR curves at 0.3 m.
pub fn detector_plots(dir: &Path, evals: &[EvalOutcome]) -> anyhow::Result<()> {
    for e in evals {
        let path = dir.join(format!("recordings_{}.png", file_stem(&e.name)));
        let title = format!("{}: corridor recordings (PeTra protocol)", e.name);
        petra_recordings_png(&e.protocol, &title, &path)?;
    }
    let curves: Vec<(&str, &crate::score::PrCurve)> = evals
        .iter()
        .filter_map(|e| {
            e.ap.iter()
                .find(|a| (a.radius_m - 0.3).abs() < 1e-9)
                .map(|a| (e.name.as_str(), &a.curve))
        })
        .collect();
    Ok(pr_curves_png(&curves, "Detection precision-recall, 0.3 m", &dir.join("pr_0.3m.png"))?)
}

/// A file-name-safe form of a detector name.
pub fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '_' })
        .collect()
}

/// Formats an optional ratio.
pub fn fmt(v: Option<f64>) -> String {
    v.map_or_else(|| "undef.".to_string(), |x| format!("{x:.3}"))
}

/// The KPI table in Markdown, with the paper's rows.
pub fn kpi_table(rows: &[KpiRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| detector | TP | FP | FN | TN | Sen | Spe | Pre | Acc | MCC | (MCC+1)/2 | AP@0.3 | AP@0.5 | MOTA | IDF1 | HOTA | people/empty frame |"
    );
    let _ = writeln!(s, "|{}", " --- |".repeat(17));
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.detector,
            r.tp,
            r.fp,
            r.fn_,
            r.tn,
            fmt(r.sen),
            fmt(r.spe),
            fmt(r.pre),
            fmt(r.acc),
            fmt(r.mcc),
            fmt(r.mcc_normalised),
            fmt(r.ap_03),
            fmt(r.ap_05),
            fmt(r.mota),
            fmt(r.idf1),
            fmt(r.hota),
            fmt(r.people_per_empty_frame),
        );
    }
    for (name, c) in paper_rows() {
        let k: PetraKpis = c.kpis();
        let _ = writeln!(
            s,
            "| *{name}* | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | – | – | – | – | – | – |",
            c.tp,
            c.fp,
            c.fn_,
            c.tn,
            fmt(k.sen),
            fmt(k.spe),
            fmt(k.pre),
            fmt(k.acc),
            fmt(k.mcc),
            fmt(k.mcc_normalised),
        );
    }
    s
}
