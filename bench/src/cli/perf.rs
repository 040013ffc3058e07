//! `scanbench perf scaling|report`.

use super::experiment::workspace_root;
use std::path::PathBuf;

/// Arguments of `scanbench perf`.
#[derive(Debug, Clone, clap::Args)]
pub struct PerfArgs {
    /// What to do.
    #[command(subcommand)]
    pub what: PerfCommand,
}

/// `scanbench perf` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum PerfCommand {
    /// Measure how the cost of ray casting (beams, scene segments), the crowd step (people)
    /// and the pallet tracker (tracks) grows with size; write `scaling.csv`, `scaling.png` and
    /// `scaling.md` (with the log-log slope: linear, log or worse) to `--out`.
    Scaling {
        /// Output folder (default `results/perf`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Fewer sizes and samples (a smoke run).
        #[arg(long)]
        quick: bool,
    },
    /// Turn the latest criterion output (`target/criterion`, after `cargo bench`) into
    /// `latest.md` (median, p95, throughput, ratio to the previous `latest.json`) in `--out`.
    Report {
        /// Criterion's output folder (default `target/criterion` of the checkout).
        #[arg(long)]
        criterion: Option<PathBuf>,
        /// Output folder (default `results/perf`).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn machine() -> String {
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load = load.split_whitespace().take(3).collect::<Vec<_>>().join(" ");
    format!(
        "Machine: {} threads available; load average (1/5/15 min) at writing: {}.",
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        if load.is_empty() { "unknown".into() } else { load }
    )
}

/// Runs `scanbench perf`.
pub fn run(args: PerfArgs) -> anyhow::Result<()> {
    let default_out = || workspace_root().join("results/perf");
    match args.what {
        PerfCommand::Scaling { out, quick } => {
            let out = out.unwrap_or_else(default_out);
            let rows = crate::perf::scaling::measure(quick);
            crate::perf::scaling::write(&rows, &out, &machine())?;
            println!("wrote {} points to {}", rows.len(), out.join("scaling.md").display());
        }
        PerfCommand::Report { criterion, out } => {
            let criterion = criterion.unwrap_or_else(|| workspace_root().join("target/criterion"));
            let out = out.unwrap_or_else(default_out);
            let n = crate::perf::report::write(&criterion, &out, &machine())?;
            println!("wrote {n} benchmarks to {}", out.join("latest.md").display());
        }
    }
    Ok(())
}
