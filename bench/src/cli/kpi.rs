//! `scanbench kpi check|update`: rerun the `ci` presets and compare their KPIs with the
//! committed baseline (`results/kpi/baseline.toml`), or rewrite it deliberately.

use crate::kpi::{baseline_of, compare, default_baseline_path, measure, read_baseline};
use std::path::PathBuf;

/// Arguments of `scanbench kpi`.
#[derive(Debug, Clone, clap::Args)]
pub struct KpiArgs {
    /// `check` fails naming every KPI outside its tolerance; `update` rewrites the baseline.
    #[arg(value_enum)]
    pub action: Action,
    /// Baseline file (default `results/kpi/baseline.toml`).
    #[arg(long)]
    pub baseline: Option<PathBuf>,
    /// Where the `ci` run writes its report (default: a temporary folder, removed after).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed of the run (`update` only; `check` uses the baseline's).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// What to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Action {
    /// Rerun and compare.
    Check,
    /// Rerun and rewrite the baseline.
    Update,
}

/// Runs `scanbench kpi`.
pub fn run(args: KpiArgs) -> anyhow::Result<()> {
    let path = args.baseline.clone().unwrap_or_else(default_baseline_path);
    let (seed, baseline) = match args.action {
        Action::Check => {
            let b = read_baseline(&path)?;
            (b.seed, Some(b))
        }
        Action::Update => (args.seed, None),
    };
    let temp = std::env::temp_dir().join(format!("scanbench-kpi-{}", std::process::id()));
    let out = args.out.clone().unwrap_or_else(|| temp.clone());
    let measured = measure(seed, &out, !args.quiet);
    if args.out.is_none() {
        std::fs::remove_dir_all(&temp).ok();
    }
    let measured = measured?;
    match baseline {
        Some(b) => {
            let failures = compare(&b, &measured);
            for (name, v) in &measured {
                let status = if failures.iter().any(|f| &f.name == name) { "FAIL" } else { "ok" };
                let want = b
                    .kpis
                    .get(name)
                    .map_or("-".into(), |k| format!("{} ± {}", k.value, k.tolerance));
                println!(
                    "{status:>4}  {name:<48} {:>10}  baseline {want}",
                    v.map_or("undef.".into(), |x| format!("{x:.4}"))
                );
            }
            if failures.is_empty() {
                println!("kpi check: {} KPIs within tolerance of {}", b.kpis.len(), path.display());
                Ok(())
            } else {
                let list: Vec<String> =
                    failures.iter().map(|f| format!("{}: {}", f.name, f.reason)).collect();
                anyhow::bail!(
                    "kpi check failed ({} of {}):\n  {}",
                    failures.len(),
                    b.kpis.len(),
                    list.join("\n  ")
                )
            }
        }
        None => {
            let b = baseline_of(seed, &measured);
            let text = format!(
                "# Regression KPIs, checked by `scanbench kpi check` in .ci/run.\n# Rewrite deliberately with `scanbench kpi update` and commit with the change that moved them.\n{}",
                toml::to_string(&b)?
            );
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir)?;
            }
            scanbench_detectors::nn::write_atomic(&path, text.as_bytes())?;
            println!("wrote {} ({} KPIs)", path.display(), b.kpis.len());
            Ok(())
        }
    }
}
