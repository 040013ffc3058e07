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
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {}
}
