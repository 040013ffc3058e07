//! `scanbench score`: scores any tracker's output (ours or another's) against ground truth, both
//! given as MOTChallenge-style point files (`frame, id, x, y, score`; see
//! [`crate::score::motchallenge`]), and prints every tracking metric (CLEAR MOT, IDF1, HOTA).
//!
//! ```text
//! scanbench score --gt GT.txt --hyp HYP.txt [--threshold-m 1.0] [--format json|md] [--out metrics.json]
//! ```

use crate::score::TrackingConfig;
use crate::score::motchallenge::{IdRule, read_file, rows_to_sequence};
use crate::score::report::score_tracking;
use anyhow::Context as _;
use std::path::PathBuf;

/// Output format of the metrics on stdout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Pretty-printed JSON (null = undefined).
    Json,
    /// A Markdown table.
    Md,
}

/// Arguments of `scanbench score`.
#[derive(Debug, clap::Args)]
pub struct ScoreArgs {
    /// Ground-truth file (`frame,id,x,y,flag`; flag 0 rows are ignored).
    #[arg(long)]
    pub gt: PathBuf,
    /// Tracker output file (`frame,id,x,y,score`).
    #[arg(long)]
    pub hyp: PathBuf,
    /// CLEAR MOT / IDF1 match distance in metres; similarity is max(0, 1 - d / (2 * threshold)).
    #[arg(long, default_value_t = 1.0)]
    pub threshold_m: f64,
    /// What to print on stdout.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
    /// Also write the JSON report to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Sequence name in the report (default: the ground-truth file stem).
    #[arg(long)]
    pub name: Option<String>,
}

/// Runs `scanbench score`.
pub fn run(args: ScoreArgs) -> anyhow::Result<()> {
    let gt = read_file(&args.gt, IdRule::Required).context("reading the ground truth")?;
    let hyp = read_file(&args.hyp, IdRule::Required).context("reading the tracker output")?;
    let name = args.name.clone().unwrap_or_else(|| {
        args.gt.file_stem().map_or("sequence".into(), |s| s.to_string_lossy().into_owned())
    });
    let seq = rows_to_sequence(&name, &gt, &hyp)?;
    let report = score_tracking(&[seq], &TrackingConfig::with_match_distance_m(args.threshold_m))?;
    let json = report.to_json()?;
    if let Some(out) = &args.out {
        std::fs::write(out, format!("{json}\n"))
            .with_context(|| format!("writing {}", out.display()))?;
    }
    match args.format {
        Format::Json => println!("{json}"),
        Format::Md => print!("{}", report.to_markdown()),
    }
    Ok(())
}
