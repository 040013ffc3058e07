//! The experiment's driver: one seed after another, each simulated, trained, evaluated and
//! written under `out/seed_<n>/`, then a summary over the seeds in `out/report.md`.

use super::data::{RecordingData, simulate};
use super::evaluate::{CnnDetector, EvalConfig, EvalOutcome, evaluate};
use super::labels::{FrameRef, bootstrap_set, exact_set, kio_set};
use super::preset::PresetConfig;
use super::report::{
    KpiRow, csv_of, detector_plots, fmt, kpi_table, kpis_png, training_png, training_rows,
    write_atomic,
};
use super::train::{PixelScores, TrainedCnn, pixel_scores, train_cnn};
use crate::experiment::stage::Stage;
use crate::label::{BootstrapConfig, KioConfig};
use anyhow::Context;
use rayon::prelude::*;
use scanbench_detectors::nn::{UNet, UNetConfig};
use scanbench_detectors::petra::{
    BaselineConfig, GeometricLegDetector, PersonEstimate, PetraConfig, PetraDetector,
    PostprocessConfig, ThresholdMode,
};
use scanbench_sim::scenario::derive_seed;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Fewest label pairs a CNN is trained on.
const MIN_PAIRS: usize = 5;

/// How to run the experiment.
#[derive(Debug, Clone)]
pub struct Options {
    /// Sizes.
    pub preset: PresetConfig,
    /// Seeds, one full run each.
    pub seeds: Vec<u64>,
    /// Output folder.
    pub out: PathBuf,
    /// Folder with the published PeTra models (`None`: do not evaluate them).
    pub petra_models: Option<PathBuf>,
    /// Progress bars and stage lines on stderr.
    pub progress: bool,
    /// Also run the KIO ablation (tag error and tag count), six more trainings per seed.
    pub ablation: bool,
    /// Keep seeds a previous run with the same configuration completed (read their rows back).
    pub resume: bool,
}

/// What one seed produced.
#[derive(Debug, Clone)]
pub struct SeedResult {
    /// The seed.
    pub seed: u64,
    /// One row per detector.
    pub rows: Vec<KpiRow>,
    /// The ablation's rows, when it ran.
    pub ablation: Option<Vec<super::ablation::AblationRow>>,
    /// Wall time, seconds.
    pub wall_s: f64,
}

/// Runs every seed and writes the summary; returns the per-seed rows.
pub fn run(opts: &Options) -> anyhow::Result<Vec<SeedResult>> {
    anyhow::ensure!(!opts.seeds.is_empty(), "no seeds given");
    opts.preset.unet.validate()?;
    opts.preset.occupancy.validate()?;
    anyhow::ensure!(
        opts.preset.unet.input_size_px == opts.preset.occupancy.size_px,
        "U-Net input {} px but occupancy map {} px",
        opts.preset.unet.input_size_px,
        opts.preset.occupancy.size_px
    );
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("creating {}", opts.out.display()))?;
    let mut results = Vec::new();
    for &seed in &opts.seeds {
        let dir = opts.out.join(format!("seed_{seed}"));
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let done = if opts.resume { finished_seed(opts, seed, &dir)? } else { None };
        let result = match done {
            Some(r) => r,
            None => run_seed(opts, seed, &dir)?,
        };
        results.push(result);
    }
    write_atomic(&opts.out.join("report.md"), summary(opts, &results).as_bytes())?;
    Ok(results)
}

/// A seed's result read back from its folder, when a previous run with the same configuration
/// completed it (`config.json` equal, `kpis.csv` and, if asked for, `ablation.csv` present).
fn finished_seed(opts: &Options, seed: u64, dir: &Path) -> anyhow::Result<Option<SeedResult>> {
    let same_config = std::fs::read(dir.join("config.json"))
        .is_ok_and(|c| c == config_json(opts, seed).unwrap_or_default().as_bytes());
    let kpis = dir.join("kpis.csv");
    let ablation = dir.join("ablation.csv");
    if !same_config || !kpis.is_file() || (opts.ablation && !ablation.is_file()) {
        return Ok(None);
    }
    let rows = super::report::rows_of_csv(&kpis)?;
    let ablation = if opts.ablation { Some(super::report::rows_of_csv(&ablation)?) } else { None };
    if opts.progress {
        eprintln!("seed {seed}: complete in {}, not rerun (--resume)", dir.display());
    }
    Ok(Some(SeedResult { seed, rows, ablation, wall_s: 0.0 }))
}

fn config_json(opts: &Options, seed: u64) -> anyhow::Result<String> {
    let config = serde_json::json!({
        "experiment": "petra-bootstrap",
        "seed": seed,
        "preset": opts.preset,
        "evaluation": EvalConfig::default(),
        "labellers": {
            "kio": format!("{:?}", KioConfig::default()),
            "bootstrap": format!("{:?}", BootstrapConfig::default()),
        },
        "scanbench_version": env!("CARGO_PKG_VERSION"),
    });
    Ok(serde_json::to_string_pretty(&config)?)
}

fn run_seed(opts: &Options, seed: u64, dir: &Path) -> anyhow::Result<SeedResult> {
    let cfg = &opts.preset;
    let st = Stage { progress: opts.progress, started: Instant::now() };
    let geo = cfg.occupancy;
    st.say(&format!("seed {seed}: preset `{}`", cfg.preset.name()));

    let v1 = simulate("petra_v1", derive_seed(seed, 1), cfg.petra_v1, &st.bar("petra_v1"))?;
    let v2 = simulate("petra_v2", derive_seed(seed, 2), cfg.petra_v2, &st.bar("petra_v2"))?;
    let mut corridor =
        simulate("corridor_eval", derive_seed(seed, 3), cfg.corridor_eval, &st.bar("corridor"))?;
    for (i, r) in corridor.iter_mut().enumerate() {
        r.name = (i + 1).to_string();
    }
    st.say(&format!(
        "simulated petra_v1 {} frames, petra_v2 {}, corridor_eval {}",
        RecordingData::total_frames(&v1),
        RecordingData::total_frames(&v2),
        RecordingData::total_frames(&corridor)
    ));

    let kio_cfg = KioConfig::default();
    let (kio, kio_refs) = kio_set(&v1, &geo, &kio_cfg)?;
    st.say(&format!(
        "KIO labels: {} pairs kept of {}",
        kio.pairs().len(),
        RecordingData::total_frames(&v1)
    ));
    let cnn_kio = train_cnn("CNN_KIO", &kio, cfg, derive_seed(seed, 10), opts.progress)?;
    st.say(&format!(
        "CNN_KIO trained in {:.1} s, threshold {}",
        cnn_kio.train_s, cnn_kio.threshold
    ));

    let kio_detector = cnn_detector(&cnn_kio, cfg)?;
    let people = detect_all(&kio_detector, &v2)?;
    let boot = bootstrap_set(&v2, &people, &geo, &BootstrapConfig::default())?;
    st.say(&format!(
        "bootstrap labels: {} pairs kept of {}",
        boot.pairs().len(),
        RecordingData::total_frames(&v2)
    ));
    let mut notes = Vec::new();
    let mut cnns = vec![cnn_kio];
    if boot.pairs().len() >= MIN_PAIRS {
        let cnn_boot =
            train_cnn("CNN_bootstrapping", &boot, cfg, derive_seed(seed, 11), opts.progress)?;
        st.say(&format!("CNN_bootstrapping trained in {:.1} s", cnn_boot.train_s));
        cnns.push(cnn_boot);
    } else {
        notes.push(format!(
            "CNN_bootstrapping not trained: CNN_KIO found people in only {} of the {} petra_v2 \
             scans (at least {MIN_PAIRS} needed).",
            boot.pairs().len(),
            RecordingData::total_frames(&v2)
        ));
    }
    let exact = exact_set(&v1, &kio_refs, &geo)?;
    let cnn_exact = train_cnn("CNN_exact", &exact, cfg, derive_seed(seed, 12), opts.progress)?;
    st.say(&format!("CNN_exact trained in {:.1} s", cnn_exact.train_s));
    cnns.push(cnn_exact);

    let eval_cfg = EvalConfig::default();
    let mut evals: Vec<EvalOutcome> = Vec::new();
    for cnn in &cnns {
        evals.push(evaluate(&cnn.name, &cnn_detector(cnn, cfg)?, &corridor, &eval_cfg)?);
    }
    let baseline = GeometricLegDetector::new(BaselineConfig::default())?;
    evals.push(evaluate("geometric baseline", &baseline, &corridor, &eval_cfg)?);
    if cfg.published_models {
        match &opts.petra_models {
            Some(models) if models.is_dir() => {
                for (file, name) in [
                    ("petra_kio.safetensors", "published PeTra KIO"),
                    ("petra_bootstrapping.safetensors", "published PeTra bootstrapping"),
                ] {
                    let path = models.join(file);
                    let net = UNet::load_keras(&path, UNetConfig::petra())
                        .with_context(|| format!("loading {}", path.display()))?;
                    let det = CnnDetector::new(PetraDetector::new(PetraConfig::original(), net)?);
                    evals.push(evaluate(name, &det, &corridor, &eval_cfg)?);
                }
            }
            other => notes.push(format!(
                "Published PeTra models not evaluated: folder {} not found.",
                other.as_ref().map_or("(none given)".into(), |p| p.display().to_string())
            )),
        }
    }
    st.say("evaluated on corridor_eval");

    let rows: Vec<KpiRow> = evals.iter().map(KpiRow::of).collect();
    let cnns: Vec<&TrainedCnn> = cnns.iter().collect();
    let all_frames: Vec<FrameRef> = corridor
        .iter()
        .enumerate()
        .flat_map(|(r, rec)| {
            (0..rec.frames.len()).map(move |f| FrameRef { recording: r, frame: f })
        })
        .collect();
    let corridor_exact = exact_set(&corridor, &all_frames, &geo)?;
    let pixels: Vec<PixelScores> =
        cnns.iter().map(|c| pixel_scores(c, &corridor_exact)).collect::<anyhow::Result<_>>()?;
    let ablation = if opts.ablation {
        let rows =
            super::ablation::run_ablation(cfg, seed, &v1, &v2, &corridor, dir, opts.progress)?;
        st.say("ablation done");
        Some(rows)
    } else {
        None
    };
    let written =
        Written { cnns: &cnns[..], pixels: &pixels, evals: &evals, rows: &rows, notes: &notes };
    write_seed(dir, opts, seed, &written, kio.label_fraction())?;
    let wall_s = st.started.elapsed().as_secs_f64();
    write_timing(dir, &cnns, wall_s)?;
    st.say(&format!("wrote {}", dir.display()));
    Ok(SeedResult { seed, rows, ablation, wall_s })
}

/// PeTra with a trained CNN at its calibrated threshold, on the preset's map geometry.
pub fn cnn_detector(cnn: &TrainedCnn, cfg: &PresetConfig) -> anyhow::Result<CnnDetector> {
    let petra = PetraConfig {
        occupancy: cfg.occupancy,
        postprocess: PostprocessConfig {
            threshold: ThresholdMode::Absolute { probability: cnn.threshold },
            ..PostprocessConfig::corrected()
        },
    };
    let mut net = cnn.net.clone();
    net.set_sparse_input(true);
    Ok(CnnDetector::new(PetraDetector::new(petra, net)?))
}

/// The people the detector finds in every frame (laser frame), per recording.
fn detect_all(
    det: &CnnDetector,
    recordings: &[RecordingData],
) -> anyhow::Result<Vec<Vec<Vec<PersonEstimate>>>> {
    use super::evaluate::PeopleDetector;
    recordings
        .par_iter()
        .map(|rec| {
            let mut d = det.clone();
            rec.frames
                .iter()
                .map(|f| Ok(d.detect(&f.robot)?.frame.people))
                .collect::<anyhow::Result<Vec<_>>>()
        })
        .collect()
}

struct Written<'a> {
    cnns: &'a [&'a TrainedCnn],
    pixels: &'a [PixelScores],
    evals: &'a [EvalOutcome],
    rows: &'a [KpiRow],
    notes: &'a [String],
}

fn write_seed(
    dir: &Path,
    opts: &Options,
    seed: u64,
    w: &Written<'_>,
    kio_label_fraction: f64,
) -> anyhow::Result<()> {
    let (cnns, evals, rows, notes) = (w.cnns, w.evals, w.rows, w.notes);
    write_atomic(&dir.join("config.json"), config_json(opts, seed)?.as_bytes())?;
    write_atomic(&dir.join("kpis.csv"), &csv_of(rows)?)?;
    write_atomic(&dir.join("training.csv"), &csv_of(&training_rows(cnns))?)?;
    for e in evals {
        let stem = super::report::file_stem(&e.name);
        write_atomic(
            &dir.join(format!("recordings_{stem}.csv")),
            e.protocol.recordings_csv()?.as_bytes(),
        )?;
    }
    detector_plots(dir, evals)?;
    training_png(cnns, &dir.join("training.png"))?;
    kpis_png(rows, &dir.join("kpis.png"))?;

    let mut md = String::new();
    let _ = writeln!(
        md,
        "# PeTra bootstrapping refit, preset `{}`, seed {seed}\n",
        opts.preset.preset.name()
    );
    let _ = writeln!(
        md,
        "Generated by `scanbench experiment petra-bootstrap --preset {} --seed {seed}`. Simulated data; the paper's rows are its real-robot numbers for comparison.\n",
        opts.preset.preset.name()
    );
    let _ = writeln!(md, "## Training\n");
    let _ = writeln!(
        md,
        "| CNN | train pairs | val pairs | label px share | epochs | final val loss | val pixel acc. | val Dice | threshold | corridor px precision | corridor px recall | corridor px Dice |"
    );
    let _ = writeln!(md, "|{}", " --- |".repeat(12));
    for (c, px) in cnns.iter().zip(w.pixels) {
        let last = c.history.last();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.4} | {} | {} | {} | {} | {} | {} | {} | {} |",
            c.name,
            c.train_pairs,
            c.val_pairs,
            c.label_fraction,
            c.history.len(),
            fmt(last.and_then(|h| h.val_loss)),
            fmt(last.and_then(|h| h.val_accuracy)),
            fmt(last.and_then(|h| h.val_dice)),
            c.threshold,
            fmt(px.precision),
            fmt(px.recall),
            fmt(px.dice)
        );
    }
    let _ = writeln!(
        md,
        "\nKIO labels mark {:.2} % of the map pixels on average. Validation numbers are on each CNN's own held-out 20 % of its *training labels* (KIO, bootstrap or exact), not on the test set. The corridor pixel columns score each CNN's thresholded output against the *exact* leg labels of every corridor scan (the test set).\n",
        100.0 * kio_label_fraction
    );
    let _ = writeln!(md, "![training](training.png)\n");
    let _ = writeln!(md, "## Corridor evaluation\n");
    let e0 = EvalConfig::default();
    let _ = writeln!(
        md,
        "PeTra protocol: a person PeTra reports for a recording is a track updated in at least {:.0} % of its frames, at its mean position; correct within {} m ({:?} matching). AP: Hungarian matching per frame, people with at least {} leg beams; MOTA/IDF1/HOTA with match distance {} m.\n",
        100.0 * e0.min_track_share,
        e0.protocol.radius_m,
        e0.protocol.matching,
        e0.ap.min_visible_beams,
        e0.tracking.match_distance_m
    );
    md.push_str(&kpi_table(rows));
    for n in notes {
        let _ = writeln!(md, "\n{n}");
    }
    let _ = writeln!(md, "\n![kpis](kpis.png)\n\n![pr](pr_0.3m.png)\n");
    for e in evals {
        let stem = super::report::file_stem(&e.name);
        let _ = writeln!(md, "![{}](recordings_{stem}.png)\n", e.name);
    }
    write_atomic(&dir.join("report.md"), md.as_bytes())
}

fn write_timing(dir: &Path, cnns: &[&TrainedCnn], wall_s: f64) -> anyhow::Result<()> {
    let train: serde_json::Map<String, serde_json::Value> =
        cnns.iter().map(|c| (c.name.clone(), serde_json::json!(c.train_s))).collect();
    let timing = serde_json::json!({
        "wall_s": wall_s,
        "train_s": train,
        "threads": rayon::current_num_threads(),
        "cpu": crate::experiment::cpu_description(),
    });
    write_atomic(&dir.join("timing.json"), serde_json::to_string_pretty(&timing)?.as_bytes())
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var =
        if v.len() > 1 { v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (m, var.sqrt())
}

/// `mean ± sd` of the values of every seed, or `undef.` when any seed's value is undefined.
fn mean_sd_cell(values: Option<Vec<f64>>) -> String {
    match values {
        Some(v) if v.len() > 1 => {
            let (m, sd) = mean_sd(&v);
            format!("{m:.3} ± {sd:.3}")
        }
        Some(v) if v.len() == 1 => format!("{:.3}", v[0]),
        _ => "undef.".into(),
    }
}

fn ablation_summary(md: &mut String, results: &[SeedResult]) {
    use super::ablation::AblationRow;
    let _ = writeln!(md, "\n## Ablation: KIO tag error and number of tags\n");
    let _ = writeln!(
        md,
        "Corridor MCC of a CNN trained on KIO labels made with the given RTLS (mean ± sd over seeds; per-seed tables in `seed_<n>/ablation.md`). The error sweep labels petra_v1 (1-2 people, so 2 tags cover everyone); the tag sweep labels petra_v2 scenes (2-4 people).\n"
    );
    let _ = writeln!(
        md,
        "| sweep | mean tag error | tags | MCC | FP | AP@0.3 |\n| --- | --- | --- | --- | --- | --- |"
    );
    let first = results[0].ablation.as_deref().unwrap_or_default();
    for (i, r) in first.iter().enumerate() {
        let col = |get: &dyn Fn(&AblationRow) -> Option<f64>| {
            mean_sd_cell(
                results
                    .iter()
                    .map(|s| s.ablation.as_ref().and_then(|a| a.get(i)).and_then(get))
                    .collect(),
            )
        };
        let _ = writeln!(
            md,
            "| {} | {:.2} m | {} | {} | {} | {} |",
            r.sweep,
            r.mean_error_m,
            r.tags,
            col(&|a| a.mcc),
            col(&|a| Some(a.fp as f64)),
            col(&|a| a.ap_03)
        );
    }
    let _ = writeln!(md, "\n![ablation](seed_{}/ablation.png)", results[0].seed);
}

fn summary(opts: &Options, results: &[SeedResult]) -> String {
    let mut md = String::new();
    let seeds: Vec<String> = results.iter().map(|r| r.seed.to_string()).collect();
    let _ = writeln!(
        md,
        "# PeTra bootstrapping refit in simulation, preset `{}`\n",
        opts.preset.preset.name()
    );
    let _ = writeln!(
        md,
        "Seeds: {} (one full simulate-train-evaluate run each, in `seed_<n>/`). Mean ± sample standard deviation over seeds; an undefined value in any seed leaves the mean undefined.\n",
        seeds.join(", ")
    );
    let _ = writeln!(
        md,
        "| detector | MCC | (MCC+1)/2 | FP | TN (of 8) | AP@0.3 | MOTA | IDF1 | people/empty frame |"
    );
    let _ = writeln!(md, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let names: Vec<String> = results[0].rows.iter().map(|r| r.detector.clone()).collect();
    for name in &names {
        let col = |get: &dyn Fn(&KpiRow) -> Option<f64>| {
            mean_sd_cell(
                results
                    .iter()
                    .map(|r| r.rows.iter().find(|x| &x.detector == name).and_then(get))
                    .collect(),
            )
        };
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {} |",
            col(&|r| r.mcc),
            col(&|r| r.mcc_normalised),
            col(&|r| Some(r.fp as f64)),
            col(&|r| Some(r.tn as f64)),
            col(&|r| r.ap_03),
            col(&|r| r.mota),
            col(&|r| r.idf1),
            col(&|r| r.people_per_empty_frame),
        );
    }
    if results.iter().all(|r| r.ablation.is_some()) {
        ablation_summary(&mut md, results);
    }
    let _ = writeln!(
        md,
        "\nPaper (real corridor, Tables 1-3): CNN_KIO MCC -0.2859, FP 16, TN 4; CNN_bootstrapping MCC 0.1852, FP 3, TN 8.\n"
    );
    let _ = writeln!(
        md,
        "Wall-clock times are in `seed_<n>/timing.json` (kept out of the reports so that a rerun gives byte-identical files).\n"
    );
    let first = results[0].seed;
    let _ = writeln!(
        md,
        "Plots of seed {first}:\n\n![kpis](seed_{first}/kpis.png)\n\n![training](seed_{first}/training.png)\n\n![pr](seed_{first}/pr_0.3m.png)\n"
    );
    md
}
