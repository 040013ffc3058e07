//! Group `generate`: dataset generation throughput, frames per second with every label written.
//!
//! - `generate/simulate`: one petra_v1 recording of 100 frames stepped through the simulator
//!   (people, robot, RTLS, scan with noise and truth), nothing written.
//! - `generate/write`: the same recording simulated and written as CSV with digests into a
//!   temp directory.
//!
//! Throughput is frames, so criterion's element rate is frames/s on one thread.

use criterion::{Criterion, SamplingMode, Throughput};
use scanbench::generate::write_recording;
use scanbench_sim::record::Simulator;
use scanbench_sim::scenario::recipe::{Overrides, Recipe};
use std::hint::black_box;

/// Frames per benchmarked recording.
const FRAMES: u32 = 100;

/// Registers the group.
pub fn group(c: &mut Criterion) {
    let recipe = Recipe::builtin("petra_v1").expect("builtin recipe");
    let ov = Overrides { recordings: Some(1), frames_per_recording: Some(FRAMES) };
    let scenario = recipe.scenario(1, 0, ov).expect("scenario");
    let mut g = c.benchmark_group("generate");
    g.throughput(Throughput::Elements(u64::from(FRAMES)));
    // Flat: a recording written is tens of milliseconds; a linear sweep of 10 samples (55
    // iterations) overruns a short measurement time.
    g.sample_size(10).sampling_mode(SamplingMode::Flat);
    g.bench_function("simulate", |b| {
        b.iter(|| {
            let sim = Simulator::new(&scenario).expect("valid");
            black_box(sim.map(|f| f.expect("frame").index).sum::<u32>())
        })
    });
    let dir = std::env::temp_dir().join(format!("scanbench-bench-generate-{}", std::process::id()));
    g.bench_function("write", |b| {
        b.iter(|| {
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).expect("temp dir");
            black_box(write_recording(&scenario, "bench", 0, &dir, || {}).expect("written"))
        })
    });
    let _ = std::fs::remove_dir_all(&dir);
    g.finish();
}
