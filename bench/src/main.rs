//! The `scanbench` command line. Each subcommand lives in `scanbench::cli::<name>`.

use clap::{Parser, Subcommand};

/// scanbench: a deterministic simulation-and-benchmark harness for 2D-LIDAR perception.
#[derive(Debug, Parser)]
#[command(name = "scanbench", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    // One variant per subcommand, each forwarding to `scanbench::cli::<name>::run`.
    /// Score a tracker's output against ground truth (MOTChallenge-style point files).
    Score(scanbench::cli::score::ScoreArgs),
    /// Cast one LIDAR scan of a scene; print a summary, write it with per-beam labels.
    Scan(scanbench::cli::scan::ScanArgs),
    /// Draw a scene, the robot, its beams and the hits coloured by label to a PNG; or the
    /// frames of a recording to PNGs and an animated GIF.
    Render(scanbench::cli::render::RenderArgs),
    /// Export a recording to a ROS 2 MCAP file (scan, odom, tf, ground-truth markers, RTLS).
    ExportMcap(scanbench::cli::ros::ExportMcapArgs),
    /// Run a people detector and tracker on the scans of an MCAP file or ROS 1 bag.
    Detect(scanbench::cli::ros::DetectArgs),
    /// Generate a synthetic dataset from a recipe (CSV recordings + manifest).
    Generate(scanbench::cli::generate::GenerateArgs),
    /// Run an end-to-end experiment (PeTra's bootstrapping refit, the pallet pipeline) and
    /// write its report.
    Experiment(scanbench::cli::experiment::ExperimentArgs),
    /// Rerun the `ci` presets and check their KPIs against `results/kpi/baseline.toml`.
    Kpi(scanbench::cli::kpi::KpiArgs),
    /// Join `generate --shard` outputs into the dataset one run would have written.
    Merge(scanbench::cli::generate::MergeArgs),
    /// Performance reports: scaling with size, and the latest criterion run as a table.
    Perf(scanbench::cli::perf::PerfArgs),
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Score(args) => scanbench::cli::score::run(args),
        Command::Scan(args) => scanbench::cli::scan::run(args),
        Command::Render(args) => scanbench::cli::render::run(args),
        Command::ExportMcap(args) => scanbench::cli::ros::run_export(args),
        Command::Detect(args) => scanbench::cli::ros::run_detect(args),
        Command::Generate(args) => scanbench::cli::generate::run(args),
        Command::Experiment(args) => scanbench::cli::experiment::run(args),
        Command::Kpi(args) => scanbench::cli::kpi::run(args),
        Command::Merge(args) => scanbench::cli::generate::run_merge(args),
        Command::Perf(args) => scanbench::cli::perf::run(args),
    }
}
