//! `scanbench experiment <name>`: the end-to-end reproductions.
//!
//! ```text
//! scanbench experiment petra-bootstrap [--preset ci|standard|paper] [--seed N | --seeds K]
//!                                      [--out DIR] [--petra-models DIR] [--quiet]
//! scanbench experiment pallets [--preset ci|standard] [--seed N] [--out DIR] [--quiet]
//! ```

use crate::experiment::pallets::{self, Preset as PalletPreset};
use crate::experiment::petra_bootstrap::{self, Preset, PresetConfig};
use std::path::PathBuf;

/// Arguments of `scanbench experiment`.
#[derive(Debug, Clone, clap::Args)]
pub struct ExperimentArgs {
    /// Which experiment.
    #[command(subcommand)]
    pub which: Which,
}

/// The experiments.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum Which {
    /// PeTra's bootstrapping refit: CNN_KIO vs CNN_bootstrapping (and CNN_exact, the geometric
    /// baseline, the published models) on the simulated corridor evaluation.
    PetraBootstrap(PetraBootstrapArgs),
    /// The EMARO thesis' pallet pipeline on simulated S3000 scans: patch detector (AP on
    /// held-out scans), box classifier k-fold, Kalman + Hungarian tracking of one and two
    /// pallets while the truck approaches, and the pose error for docking.
    Pallets(PalletsArgs),
}

/// Arguments of `scanbench experiment pallets`.
#[derive(Debug, Clone, clap::Args)]
pub struct PalletsArgs {
    /// Size preset: `ci` (minutes: 120 scans, narrow networks, 64² classifier canvases) or
    /// `standard` (565 scans, the thesis' Table 5.3 patch network, 125² classifier, k = 5, 10).
    #[arg(long, value_enum, default_value_t = PalletPreset::Ci)]
    pub preset: PalletPreset,
    /// Seed of the simulated data, the splits and the weights.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (default `results/pallets/<preset>` in the scanbench checkout holding the
    /// current directory, else in the one this binary was built from).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the preset's configuration (JSON) and exit.
    #[arg(long)]
    pub dry_run: bool,
    /// Use this configuration (JSON, as `--dry-run` prints it, edited) instead of the preset's.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `scanbench experiment petra-bootstrap`.
#[derive(Debug, Clone, clap::Args)]
pub struct PetraBootstrapArgs {
    /// Size preset: `ci` (minutes; 128² maps at 4 cm, a small U-Net), `standard` (PeTra U-Net,
    /// under an hour on 2 cores), `paper` (the paper's 57,827 + 16,408 pairs, 30 epochs).
    #[arg(long, value_enum, default_value_t = Preset::Ci)]
    pub preset: Preset,
    /// First seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Number of seeds (seed, seed+1, …), each a full run; the report gives mean and spread.
    #[arg(long, default_value_t = 1)]
    pub seeds: u64,
    /// Output folder (default `results/petra_bootstrap/<preset>` in the scanbench checkout
    /// holding the current directory, else in the one this binary was built from).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Folder with the published PeTra models (default: `$SCANBENCH_PETRA_MODELS`, else
    /// `../shared/petra_models` beside the current directory or the checkout, if present; the
    /// rows are skipped, with a note, when it is missing).
    #[arg(long)]
    pub petra_models: Option<PathBuf>,
    /// Print the preset's configuration (JSON) and exit.
    #[arg(long)]
    pub dry_run: bool,
    /// Use this configuration (JSON, as `--dry-run` prints it, edited) instead of the preset's.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Also run the KIO ablation per seed: tag error 0 / 15 / 30 / 60 cm and 2 tags vs one per
    /// person, each a CNN trained and scored on the corridor (six more trainings).
    #[arg(long)]
    pub ablation: bool,
    /// Keep the seeds that a previous run into `--out` with the same configuration completed
    /// (their rows are read back) and run only the others; the summary covers all.
    #[arg(long)]
    pub resume: bool,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs `scanbench experiment`.
pub fn run(args: ExperimentArgs) -> anyhow::Result<()> {
    match args.which {
        Which::PetraBootstrap(a) => run_petra_bootstrap(a),
        Which::Pallets(a) => run_pallets(a),
    }
}

/// The checkout's root folder, where outputs go by default: the scanbench checkout that holds
/// the current directory, else the one this binary was built from. (The build path alone is
/// not enough: a target folder shared between clones keeps the first clone's path, so a
/// second clone's runs would write into the first.)
pub fn workspace_root() -> PathBuf {
    let built = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let built = built.parent().unwrap_or(built).to_path_buf();
    std::env::current_dir().ok().and_then(|cwd| checkout_holding(&cwd)).unwrap_or(built)
}

/// The nearest folder at or above `dir` that is a scanbench checkout (its `bench/Cargo.toml`
/// names the `scanbench` package).
fn checkout_holding(dir: &std::path::Path) -> Option<PathBuf> {
    dir.ancestors()
        .find(|d| {
            std::fs::read_to_string(d.join("bench/Cargo.toml"))
                .is_ok_and(|toml| toml.lines().any(|l| l.trim() == "name = \"scanbench\""))
        })
        .map(std::path::Path::to_path_buf)
}

/// The published PeTra models' folder when `--petra-models` is not given:
/// `$SCANBENCH_PETRA_MODELS` if set, else the first existing `../shared/petra_models` beside
/// the current directory or beside the checkout this binary was built from. (Only the run-time
/// places are reliable: a target folder shared between clones keeps the first clone's path.)
pub fn default_models() -> PathBuf {
    if let Some(dir) = std::env::var_os("SCANBENCH_PETRA_MODELS") {
        return dir.into();
    }
    let beside = |root: PathBuf| root.join("../shared/petra_models");
    let built = beside(workspace_root());
    std::env::current_dir().map(beside).into_iter().find(|d| d.is_dir()).unwrap_or(built)
}

fn run_petra_bootstrap(a: PetraBootstrapArgs) -> anyhow::Result<()> {
    anyhow::ensure!(a.seeds >= 1, "--seeds must be at least 1");
    let preset = match &a.config {
        None => PresetConfig::of(a.preset),
        Some(path) => read_config(path)?,
    };
    let out = a
        .out
        .unwrap_or_else(|| workspace_root().join("results/petra_bootstrap").join(a.preset.name()));
    if a.dry_run {
        println!("{}", serde_json::to_string_pretty(&preset)?);
        return Ok(());
    }
    if a.preset == Preset::Paper && !a.quiet {
        eprintln!(
            "preset `paper`: 57,827 + 16,408 simulated pairs at 256², three PeTra U-Nets trained \
             for 30 epochs each (~5.2 M image-steps). At the fast path's training rate on 2 \
             cores (results/perf/cnn.md) expect many hours; the `standard` preset is the \
             practical one."
        );
    }
    let seeds: Vec<u64> = (a.seed..a.seed + a.seeds).collect();
    let opts = petra_bootstrap::Options {
        preset,
        seeds,
        out: out.clone(),
        petra_models: Some(a.petra_models.unwrap_or_else(default_models)),
        progress: !a.quiet,
        ablation: a.ablation,
        resume: a.resume,
    };
    let results = petra_bootstrap::run(&opts)?;
    for r in &results {
        println!("seed {} ({:.0} s):", r.seed, r.wall_s);
        for row in &r.rows {
            println!(
                "  {:<32} MCC {:>7}  FP {:>3}  TN {}  AP@0.3 {:>6}  MOTA {:>7}",
                row.detector,
                petra_bootstrap_fmt(row.mcc),
                row.fp,
                row.tn,
                petra_bootstrap_fmt(row.ap_03),
                petra_bootstrap_fmt(row.mota)
            );
        }
    }
    println!("report: {}", out.join("report.md").display());
    Ok(())
}

fn petra_bootstrap_fmt(v: Option<f64>) -> String {
    v.map_or_else(|| "undef.".into(), |x| format!("{x:.3}"))
}

fn read_config<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> anyhow::Result<T> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
    serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}: not a preset configuration: {e}", path.display()))
}

fn run_pallets(a: PalletsArgs) -> anyhow::Result<()> {
    let preset = match &a.config {
        None => pallets::PresetConfig::of(a.preset),
        Some(path) => read_config(path)?,
    };
    if a.dry_run {
        println!("{}", serde_json::to_string_pretty(&preset)?);
        return Ok(());
    }
    let out =
        a.out.unwrap_or_else(|| workspace_root().join("results/pallets").join(a.preset.name()));
    let opts = pallets::Options { preset, seed: a.seed, out: out.clone(), progress: !a.quiet };
    let r = pallets::run(&opts)?;
    let h = &r.headline;
    println!("pallets, seed {} ({:.0} s):", a.seed, r.wall_s);
    println!("  detector AP@0.5       {}", petra_bootstrap_fmt(h.detector_ap50));
    println!("  classifier k-fold     {}", petra_bootstrap_fmt(h.kfold_accuracy));
    println!("  pallets confirmed     {:.0} %", 100.0 * h.confirmed_share);
    println!("  mean confirm frame    {}", petra_bootstrap_fmt(h.mean_confirm_frame));
    println!("  false tracks          {}", h.false_tracks);
    println!(
        "  pose error at confirm {} cm, {} deg",
        petra_bootstrap_fmt(h.mean_pos_err_confirm_cm),
        petra_bootstrap_fmt(h.mean_yaw_err_confirm_deg)
    );
    println!(
        "  pose error at end     {} cm, {} deg",
        petra_bootstrap_fmt(h.mean_pos_err_end_cm),
        petra_bootstrap_fmt(h.mean_yaw_err_end_deg)
    );
    println!("report: {}", out.join("report.md").display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::checkout_holding;
    use std::path::Path;

    #[test]
    fn outputs_go_to_the_checkout_holding_the_current_directory() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        assert_eq!(checkout_holding(&root.join("sim/src")).as_deref(), Some(root));
        assert_eq!(checkout_holding(root).as_deref(), Some(root));

        let tmp = std::env::temp_dir().join(format!("scanbench-root-{}", std::process::id()));
        let (clone, other) = (tmp.join("clone"), tmp.join("other"));
        for (dir, name) in [(&clone, "scanbench"), (&other, "something-else")] {
            std::fs::create_dir_all(dir.join("bench")).unwrap();
            std::fs::create_dir_all(dir.join("results/deep")).unwrap();
            let toml = format!("[package]\nname = \"{name}\"\n");
            std::fs::write(dir.join("bench/Cargo.toml"), toml).unwrap();
        }
        let found = (checkout_holding(&clone.join("results/deep")), checkout_holding(&other));
        std::fs::remove_dir_all(&tmp).unwrap();
        assert_eq!(found.0, Some(clone));
        assert_eq!(found.1, None, "a folder whose bench/ is another package is no checkout");
    }
}
