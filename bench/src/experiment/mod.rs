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

/// The CPU the run's wall times were measured on, for `timing.json`: the model name, family
/// and model from `/proc/cpuinfo` (Linux), and which of AVX2 and AVX-512F it has, since the
/// kernels dispatch on them. Timings from different machines are not comparable.
pub fn cpu_description() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |name: &str| {
        info.lines()
            .find(|l| l.split(':').next().is_some_and(|k| k.trim() == name))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
    };
    let model = field("model name").unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let family = match (field("cpu family"), field("model")) {
        (Some(f), Some(m)) => format!(" (family {f}, model {m})"),
        _ => String::new(),
    };
    #[cfg(target_arch = "x86_64")]
    let features = format!(
        ", avx2 {}, avx512f {}",
        std::arch::is_x86_feature_detected!("avx2"),
        std::arch::is_x86_feature_detected!("avx512f")
    );
    #[cfg(not(target_arch = "x86_64"))]
    let features = String::new();
    format!("{model}{family}{features}")
}

#[cfg(test)]
mod tests {
    #[test]
    fn cpu_description_names_the_model_and_the_dispatched_features() {
        let d = super::cpu_description();
        assert!(!d.trim().is_empty());
        #[cfg(target_arch = "x86_64")]
        {
            let avx2 = std::arch::is_x86_feature_detected!("avx2");
            assert!(d.contains(&format!("avx2 {avx2},")), "{d}");
            assert!(d.ends_with("true") || d.ends_with("false"), "{d}");
        }
        #[cfg(target_os = "linux")]
        if std::fs::read_to_string("/proc/cpuinfo").is_ok_and(|i| i.contains("cpu family")) {
            assert!(d.contains(" (family "), "{d}");
        }
    }
}
