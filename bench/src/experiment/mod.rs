//! Experiments: end-to-end reproductions of the source studies, each run from
//! `scanbench experiment <name>` and writing its report under a folder the user names.

pub mod pallets;
pub mod petra_bootstrap;
pub(crate) mod stage;

use anyhow::Context;
use indicatif::ProgressBar;
use rayon::prelude::*;
use scanbench_sim::scenario::Scenario;
use scanbench_sim::scenario::recipe::{Overrides, Recipe};

/// Runs `one` on every scenario of the built-in recipe `name` at `overrides` for `seed`, in
/// parallel over recordings (each has its own seed, so the result does not depend on the
/// thread count), with `bar` counting frames.
pub(crate) fn for_each_recording<T: Send>(
    name: &str,
    seed: u64,
    overrides: Overrides,
    bar: &ProgressBar,
    one: impl Fn(&Scenario) -> anyhow::Result<T> + Sync,
) -> anyhow::Result<Vec<T>> {
    let recipe = Recipe::builtin(name).with_context(|| format!("recipe `{name}`"))?;
    let n = recipe.recording_count(overrides);
    anyhow::ensure!(n >= 1, "set `{}` has no recordings", recipe.name);
    let total: u64 = (0..n).map(|i| u64::from(recipe.frames_of(i, overrides))).sum();
    bar.set_length(total);
    bar.set_position(0);
    (0..n).into_par_iter().map(|i| one(&recipe.scenario(seed, i, overrides)?)).collect()
}
