//! The pallet experiment's report: CSV tables, plots of tracks over frames, Markdown.

use super::Headline;
use super::preset::PresetConfig;
use super::tracking::{TrackPoint, TrackingOutcome};
use super::train::{EpochRow, FoldRow, SampleCounts};
use crate::experiment::petra_bootstrap::report::{csv_of, write_atomic};
use crate::font::{FONT, draw_legend, render_png};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

pub use crate::experiment::petra_bootstrap::report::fmt;

/// What the report is written from.
pub struct Inputs<'a> {
    /// Output folder.
    pub out: &'a Path,
    /// Configuration.
    pub cfg: &'a PresetConfig,
    /// Seed.
    pub seed: u64,
    /// Detector training samples.
    pub counts: SampleCounts,
    /// Training scans.
    pub n_train: usize,
    /// Held-out scans.
    pub n_test: usize,
    /// Held-out scans with a visible pallet.
    pub n_test_with_pallet: usize,
    /// Training histories.
    pub epochs: &'a [EpochRow],
    /// k-fold results.
    pub folds: &'a [FoldRow],
    /// Tracking results of the pipeline (detector + classifier).
    pub tracking: &'a TrackingOutcome,
    /// Tracking results with the detector alone feeding the tracker.
    pub detector_only: &'a TrackingOutcome,
    /// Headline numbers.
    pub headline: &'a Headline,
    /// Wall time, seconds.
    pub wall_s: f64,
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "—".into(), |x| format!("{x:.digits$}"))
}

/// Writes every file of the report.
pub fn write(i: &Inputs) -> anyhow::Result<()> {
    let out = i.out;
    let config = serde_json::json!({ "seed": i.seed, "preset": i.cfg });
    write_atomic(&out.join("config.json"), serde_json::to_string_pretty(&config)?.as_bytes())?;
    write_atomic(&out.join("headline.json"), serde_json::to_string_pretty(i.headline)?.as_bytes())?;
    write_atomic(&out.join("training.csv"), &csv_of(i.epochs)?)?;
    write_atomic(&out.join("kfold.csv"), &csv_of(i.folds)?)?;
    write_atomic(&out.join("tracking_paths.csv"), &csv_of(&i.tracking.paths)?)?;
    write_atomic(&out.join("tracking_pallets.csv"), &csv_of(&i.tracking.pallets)?)?;
    write_atomic(&out.join("track_points.csv"), &csv_of(&i.tracking.points)?)?;
    let timing = serde_json::json!({
        "cpu": crate::experiment::cpu_description(),
        "threads": rayon::current_num_threads(),
        "wall_s": i.wall_s,
        "frames": "each path's frames detected ahead, shared out among the threads, then tracked in order",
        "seconds_per_path": i.tracking.seconds_per_path,
    });
    write_atomic(&out.join("timing.json"), serde_json::to_string_pretty(&timing)?.as_bytes())?;
    let mut plots = Vec::new();
    for p in &i.tracking.paths {
        let name = format!("tracks_{}.png", p.path);
        let pts: Vec<&TrackPoint> = i.tracking.points.iter().filter(|t| t.path == p.path).collect();
        tracks_png(&p.path, &pts, p.frames, &out.join(&name))?;
        plots.push(name);
    }
    write_atomic(&out.join("report.md"), markdown(i, &plots).as_bytes())
}

fn tracks_png(path: &str, pts: &[&TrackPoint], frames: usize, file: &Path) -> anyhow::Result<()> {
    render_png(file, (640, 360), |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(format!("{path}: tracks over frames (lateral position)"), (FONT, 16))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..(frames.max(1) as f64 + 1.0), -3.0..3.0)?;
        chart
            .configure_mesh()
            .x_desc("frame")
            .y_desc("lateral y (m, left +)")
            .label_style((FONT, 12))
            .draw()?;
        let truth_ids: std::collections::BTreeSet<u32> =
            pts.iter().filter(|p| p.track == 0).map(|p| p.pallet).collect();
        for (k, id) in truth_ids.iter().enumerate() {
            let line: Vec<(f64, f64)> = pts
                .iter()
                .filter(|p| p.track == 0 && p.pallet == *id)
                .map(|p| (p.frame as f64, p.y_m))
                .collect();
            let colour = RGBColor(60, 60, 60);
            let s = chart.draw_series(DashedLineSeries::new(line, 6, 4, colour.stroke_width(2)))?;
            if k == 0 {
                s.label("truth pallet (box centre)").legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2))
                });
            }
        }
        let ids: std::collections::BTreeSet<u64> =
            pts.iter().filter(|p| p.track > 0).map(|p| p.track).collect();
        for id in ids {
            let colour = Palette99::pick(id as usize).to_rgba();
            let track: Vec<&&TrackPoint> = pts.iter().filter(|p| p.track == id).collect();
            chart.draw_series(LineSeries::new(
                track.iter().map(|p| (p.frame as f64, p.y_m)),
                colour.stroke_width(1),
            ))?;
            chart.draw_series(track.iter().map(|p| {
                let style = if p.shown { colour.filled() } else { colour.stroke_width(1) };
                Circle::new((p.frame as f64, p.y_m), 3, style)
            }))?;
        }
        let hollow = RGBColor(120, 120, 120);
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label("track: filled = shown, hollow = tentative")
            .legend(move |(x, y)| Circle::new((x + 8, y), 3, hollow.stroke_width(1)));
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

fn markdown(i: &Inputs, plots: &[String]) -> String {
    let h = i.headline;
    let c = i.cfg;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Pallet detection, classification and tracking (preset `{}`, seed {})\n",
        c.preset.name(),
        i.seed
    );
    let _ = writeln!(
        s,
        "Simulated SICK S3000 scans (761 beams, plane 6 cm above the floor, cutting the blocks) in \
         the EMARO lab, drawn as {0} × {0} images of a {1} m × {2} m window. The thesis' pipeline \
         (EmaroLab/PDT) with exact truth boxes: each pallet's box is the padded box of the beams \
         the simulator says hit it (noise-free ranges), when at least 3 do.\n",
        c.detector.image.size_px, c.detector.image.lateral_m, c.detector.image.forward_m
    );
    let _ = writeln!(s, "## Headline\n");
    let _ = writeln!(s, "| KPI | value | thesis |\n| --- | ---: | ---: |");
    let _ = writeln!(s, "| detector AP@0.5 (held-out scans) | {} | — |", opt(h.detector_ap50, 3));
    let _ = writeln!(s, "| detector AP@0.3 | {} | — |", opt(h.detector_ap30, 3));
    let _ = writeln!(
        s,
        "| detector + classifier AP@0.5 / AP@0.3 | {} / {} | — |",
        opt(h.pipeline_ap50, 3),
        opt(h.pipeline_ap30, 3)
    );
    let _ = writeln!(
        s,
        "| classifier k-fold accuracy (k = {}) | {} | 99.58 % |",
        c.classifier.folds.first().map_or("—".into(), |k| k.to_string()),
        h.kfold_accuracy.map_or("—".into(), |a| format!("{:.2} %", 100.0 * a))
    );
    let _ = writeln!(
        s,
        "| pallets confirmed on the tracking paths | {:.0} % | all |",
        100.0 * h.confirmed_share
    );
    let _ = writeln!(s, "| mean frame of confirmation | {} | — |", opt(h.mean_confirm_frame, 1));
    let _ = writeln!(s, "| false tracks (all paths) | {} | — |", h.false_tracks);
    let _ = writeln!(
        s,
        "| pose error at confirmation, position / yaw (mod 180°) | {} cm / {}° | (future work) |",
        opt(h.mean_pos_err_confirm_cm, 1),
        opt(h.mean_yaw_err_confirm_deg, 1)
    );
    let _ = writeln!(
        s,
        "| pose error at the end, position | {} cm | (future work) |",
        opt(h.mean_pos_err_end_cm, 1)
    );
    let _ = writeln!(
        s,
        "| pose error at the end, yaw (mod 180°) | {}° | (future work) |\n",
        opt(h.mean_yaw_err_end_deg, 1)
    );

    let _ = writeln!(s, "## Detector (thesis Table 5.3)\n");
    let _ = writeln!(
        s,
        "Patch network {0}×{0}×3 → 2 × conv 3×3×{1} (pad 1, ReLU) → max-pool 3/1 → FC {2} → ReLU → \
         FC 2 → softmax; SGD with momentum 0.9, lr {3}, batch {4}, {5} epochs. Trained on {6} \
         scans ({7} positives: proposals with IoU ≥ 0.6 and the truth boxes, ±90° rotations of \
         every scan with a pallet; {8} negatives with IoU in [0.1, 0.3]; {9} background \
         proposals, IoU < 0.1, {10} sampled per image: without them the scans with no pallet \
         would give no negatives at all). Scored on the {11} held-out scans ({12} with a visible \
         pallet): NMS at {13}, score ≥ {14}, VOC all-point AP.\n",
        c.detector.patch,
        c.patch_net.filters,
        c.patch_net.hidden,
        c.schedule.detector_lr,
        c.schedule.detector_batch,
        c.schedule.detector_epochs,
        i.n_train,
        i.counts.positives,
        i.counts.near_negatives,
        i.counts.background,
        c.schedule.background_per_scan,
        i.n_test,
        i.n_test_with_pallet,
        c.detector.nms_overlap,
        c.detector.score_threshold
    );
    let _ = writeln!(
        s,
        "| net | epoch | train loss | train acc. | val loss | val acc. |\n| --- | ---: | ---: | ---: | ---: | ---: |"
    );
    for e in i.epochs {
        let _ = writeln!(
            s,
            "| {} | {} | {:.4} | {} | {} | {} |",
            e.net,
            e.epoch,
            e.train_loss,
            opt(e.train_accuracy, 3),
            opt(e.val_loss, 4),
            opt(e.val_accuracy, 3)
        );
    }
    let k = &c.classifier;
    let _ = writeln!(s, "\n## Classifier k-fold (thesis Tables 5.4-5.5)\n");
    let _ = writeln!(
        s,
        "Each truth box (positive) and one background proposal per scan (negative), pasted on a \
         blank canvas (the image masked to the box) resampled to {0}² → conv {1}×{1}×{2} → ReLU → \
         max-pool {3}/2 → FC 2 → softmax; SGD lr {4}, momentum 0.9, batch {5}, {6} epochs a fold. \
         The thesis' canvas is 250² with a 20×20 kernel; this preset scales both by {7:.2}. Folds \
         are drawn over scans and each fold's model never sees its test fold (the original's \
         `find(Indices~=1)` trained every fold on the same split, leaking test data).\n",
        k.canvas,
        k.kernel,
        k.filters,
        k.pool,
        k.learning_rate,
        k.batch_size,
        k.epochs,
        k.canvas as f64 / 250.0
    );
    let _ = writeln!(
        s,
        "| k | fold | test samples | correct | accuracy |\n| ---: | ---: | ---: | ---: | ---: |"
    );
    for f in i.folds {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.2} % |",
            f.k,
            f.fold,
            f.test,
            f.correct,
            100.0 * f.accuracy
        );
    }
    for &kk in &k.folds {
        let rows: Vec<&FoldRow> = i.folds.iter().filter(|f| f.k == kk).collect();
        let test: usize = rows.iter().map(|f| f.test).sum();
        let correct: usize = rows.iter().map(|f| f.correct).sum();
        let accs: Vec<f64> = rows.iter().map(|f| f.accuracy).collect();
        let m = accs.iter().sum::<f64>() / accs.len().max(1) as f64;
        let sd = (accs.iter().map(|a| (a - m).powi(2)).sum::<f64>()
            / (accs.len().max(2) - 1) as f64)
            .sqrt();
        let _ = writeln!(
            s,
            "| **{kk}** | all | {test} | {correct} | **{:.2} %** (folds {:.2} ± {:.2} %) |",
            100.0 * correct as f64 / test.max(1) as f64,
            100.0 * m,
            100.0 * sd
        );
    }
    let _ = writeln!(
        s,
        "\n## Tracking (`pallet_tracks`: the truck drives 4 m towards one or two pallets)\n"
    );
    let _ = writeln!(
        s,
        "Constant-velocity Kalman on the box centre, Hungarian on 1 − IoU (no match above {}), box \
         size averaged over {}, window {} frames; deleted when (age ≤ {} and visibility ≤ {}) or \
         max ≤ {} or mean ≤ {}; shown when (age > {} and max > {}) or age > {}. A track follows a \
         pallet when its box overlaps the truth box by IoU ≥ {}. Pose: the returns in the track's box \
         fitted by a rectangle (search-based L-shape fitting, closeness criterion, Zhang et al. \
         2017); the faces seen tell the 1200 mm side from the 800 mm one, the centre lies half \
         the EPAL footprint behind them.\n",
        c.tracker.max_cost,
        c.tracker.size_window,
        c.tracker.time_window,
        c.tracker.age_thresh,
        c.tracker.vis_thresh,
        c.tracker.max_score_thresh,
        c.tracker.min_confidence,
        c.tracker.age_thresh,
        c.tracker.max_score_thresh,
        c.tracker.show_age,
        super::tracking::FOLLOW_IOU
    );
    let _ = writeln!(
        s,
        "The tracker is fed by the pipeline of the thesis' `detectPallets`: the detector's boxes \
         after NMS, kept when the classifier stage (the Table 5.4 network trained on the \
         detector's {} training scans, the held-out scans unseen) gives them a pallet \
         probability ≥ {}. The same paths with the detector alone feeding the tracker:\n",
        i.n_train, c.classifier.threshold
    );
    let _ = writeln!(
        s,
        "| tracker fed by | pallets confirmed | mean frame | false tracks | false shown | pos. err. end | yaw err. end |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    for (name, t) in [("detector + classifier", i.tracking), ("detector alone", i.detector_only)] {
        let confirmed: Vec<f64> =
            t.pallets.iter().filter_map(|p| p.confirmed_frame).map(|f| f as f64).collect();
        let mean = |v: Vec<f64>| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        let _ = writeln!(
            s,
            "| {name} | {} of {} | {} | {} | {} | {} cm | {}° |",
            confirmed.len(),
            t.pallets.len(),
            opt(mean(confirmed.clone()), 1),
            t.paths.iter().map(|p| p.false_tracks).sum::<usize>(),
            t.paths.iter().map(|p| p.false_tracks_shown).sum::<usize>(),
            opt(mean(t.pallets.iter().filter_map(|p| p.pos_err_end_cm).collect()), 1),
            opt(mean(t.pallets.iter().filter_map(|p| p.yaw_err_end_deg).collect()), 1),
        );
    }
    let _ = writeln!(s, "\nPer path and per pallet, detector + classifier:\n");
    let _ = writeln!(
        s,
        "| path | frames | pallets | confirmed | tracks created | false tracks | false deleted | false shown |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    for p in &i.tracking.paths {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            p.path,
            p.frames,
            p.pallets,
            p.confirmed,
            p.tracks_created,
            p.false_tracks,
            p.false_tracks_deleted,
            p.false_tracks_shown
        );
    }
    let _ = writeln!(
        s,
        "\n| path | pallet | confirmed at frame | pos. err. at confirm | yaw err. at confirm | pos. err. at end | yaw err. at end | frames followed / visible |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    for p in &i.tracking.pallets {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} cm | {}° | {} cm | {}° | {} / {} |",
            p.path,
            p.pallet,
            p.confirmed_frame.map_or("never".into(), |f| f.to_string()),
            opt(p.pos_err_confirm_cm, 1),
            opt(p.yaw_err_confirm_deg, 1),
            opt(p.pos_err_end_cm, 1),
            opt(p.yaw_err_end_deg, 1),
            p.frames_followed,
            p.frames_visible
        );
    }
    let _ = writeln!(
        s,
        "\nProcessing time of each 40-frame path (detector + tracker + pose, wall time on this \
         machine; the thesis: 11 s and 12 s in MATLAB) is in `timing.json`, kept out of this \
         report so that the report is byte-identical for a seed.\n"
    );
    for p in plots {
        let _ = writeln!(s, "![{p}]({p})\n");
    }
    s
}
