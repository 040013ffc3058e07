//! `scanbench generate` and `scanbench merge`: synthetic datasets from recipes.
//!
//! ```text
//! scanbench generate --recipe petra_v1 --out DIR --seed N [--shard I/N] [--recordings K]
//!                    [--frames-per-recording F] [--threads T] [--quiet] [--bench]
//! scanbench merge SHARD_DIR... --out DIR
//! ```

use crate::generate::{GenerateOptions, Shard, generate, merge};
use scanbench_sim::scenario::recipe::{Overrides, Recipe};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `scanbench generate`.
#[derive(Debug, Clone, clap::Args)]
pub struct GenerateArgs {
    /// Recipe name (petra_v1, petra_v2, corridor_eval, pallet_scans, pallet_tracks) or a TOML path.
    #[arg(long)]
    pub recipe: String,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Dataset seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Generate only slice I of N (0-based: recordings with index % N == I).
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Number of recordings (default: the recipe's).
    #[arg(long)]
    pub recordings: Option<u32>,
    /// Frames per recording (default: the recipe's).
    #[arg(long)]
    pub frames_per_recording: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    /// Print the generation rate (frames/s with labels written) at the end.
    #[arg(long)]
    pub bench: bool,
    /// Also render a PNG strip of the first recording to this path.
    #[arg(long)]
    pub strip: Option<PathBuf>,
}

/// Arguments of `scanbench merge`.
#[derive(Debug, Clone, clap::Args)]
pub struct MergeArgs {
    /// Shard directories written by `generate --shard`.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `scanbench generate`.
pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    let recipe = Recipe::from_name_or_path(&args.recipe)?;
    let opts = GenerateOptions {
        recipe,
        seed: args.seed,
        overrides: Overrides {
            recordings: args.recordings,
            frames_per_recording: args.frames_per_recording,
        },
        shard: args.shard.map(|s| s.0),
        out: args.out.clone(),
        threads: args.threads,
        progress: !args.quiet,
    };
    let start = Instant::now();
    let m = generate(&opts)?;
    let secs = start.elapsed().as_secs_f64();
    println!(
        "{}: {} recordings, {} frames in {} ({:.1} s)",
        m.recipe.name,
        m.recordings.len(),
        m.frames,
        args.out.display(),
        secs
    );
    if let (Some(path), Some(first)) = (&args.strip, m.recordings.first()) {
        let rec = crate::generate::Recording::load(&args.out.join(&first.name))?;
        crate::generate::render_strip(&rec, 4, 320, path)?;
        println!("strip of {} written to {}", first.name, path.display());
    }
    if args.bench {
        println!("generate: {:.0} frames/s with labels written", m.frames as f64 / secs.max(1e-9));
    }
    Ok(())
}

/// Runs `scanbench merge`.
pub fn run_merge(args: MergeArgs) -> anyhow::Result<()> {
    let m = merge(&args.shards, &args.out)?;
    println!(
        "merged {} shards: {} recordings, {} frames in {}",
        args.shards.len(),
        m.recordings.len(),
        m.frames,
        args.out.display()
    );
    Ok(())
}
