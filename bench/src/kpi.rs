//! Regression KPIs: the headline numbers of the `ci` presets, committed with a tolerance each
//! in `results/kpi/baseline.toml`, rerun and compared by `scanbench kpi check`.

use crate::experiment::pallets;
use crate::experiment::petra_bootstrap::{self, KpiRow, Preset, PresetConfig};
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One committed KPI.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Kpi {
    /// The committed value.
    pub value: f64,
    /// Allowed absolute deviation.
    pub tolerance: f64,
}

/// `results/kpi/baseline.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Baseline {
    /// What produced the values and why the tolerances are what they are.
    pub about: String,
    /// Seed of the `ci` run.
    pub seed: u64,
    /// KPIs by name (`petra_bootstrap.<detector>.<kpi>`), sorted.
    pub kpis: BTreeMap<String, Kpi>,
}

/// Tolerance of a KPI by its kind. The `ci` run is bit-for-bit deterministic on one machine
/// and build, so on CI's machine the values repeat exactly; the tolerances absorb what a
/// different CPU or compiler could change (a few pixels of a probability map flip at the
/// calibrated threshold, moving a track in or out of a recording): about one recording's worth
/// of the 25-recording protocol for the ratios, a couple of detections for counts.
pub fn tolerance_of(kpi: &str) -> f64 {
    match kpi {
        "mcc" => 0.10,
        "ap_03" | "idf1" => 0.05,
        "mota" => 0.10,
        "fp" => 3.0,
        // Pallets (`ci`: 36 held-out scans, 9 tracked pallets on 6 paths).
        "detector_ap50" => 0.10,
        "kfold_accuracy" => 0.05,
        "confirmed_share" => 0.12,
        "mean_confirm_frame" => 1.0,
        "false_tracks" => 4.0,
        // Mean over 9 pallets of ~2 cm: one pallet's pose going wrong by 20 cm or more moves it
        // by over 2 cm.
        "pose_err_confirm_cm" => 2.0,
        _ => 0.05,
    }
}

/// The measured KPIs of a `ci` run's rows.
pub fn kpis_of(rows: &[KpiRow]) -> BTreeMap<String, Option<f64>> {
    let mut out = BTreeMap::new();
    for r in rows {
        let stem = r.detector.replace(' ', "_");
        for (k, v) in [
            ("mcc", r.mcc),
            ("ap_03", r.ap_03),
            ("mota", r.mota),
            ("idf1", r.idf1),
            ("fp", Some(r.fp as f64)),
        ] {
            out.insert(format!("petra_bootstrap.{stem}.{k}"), v);
        }
    }
    out
}

/// The measured KPIs of a pallet `ci` run.
pub fn pallet_kpis(h: &pallets::Headline) -> BTreeMap<String, Option<f64>> {
    BTreeMap::from([
        ("pallets.detector_ap50".to_string(), h.detector_ap50),
        ("pallets.kfold_accuracy".to_string(), h.kfold_accuracy),
        ("pallets.confirmed_share".to_string(), Some(h.confirmed_share)),
        ("pallets.mean_confirm_frame".to_string(), h.mean_confirm_frame),
        ("pallets.false_tracks".to_string(), Some(h.false_tracks as f64)),
        ("pallets.pose_err_confirm_cm".to_string(), h.mean_pos_err_confirm_cm),
    ])
}

/// Runs the `ci` presets of the PeTra experiment (without the published models, so it needs
/// nothing outside the checkout) into `out` and of the pallet experiment into `out/pallets`,
/// and returns their KPIs.
pub fn measure(
    seed: u64,
    out: &Path,
    progress: bool,
) -> anyhow::Result<BTreeMap<String, Option<f64>>> {
    let opts = petra_bootstrap::Options {
        preset: PresetConfig { published_models: false, ..PresetConfig::of(Preset::Ci) },
        seeds: vec![seed],
        out: out.to_path_buf(),
        petra_models: None,
        progress,
        ablation: false,
        resume: false,
    };
    let results = petra_bootstrap::run(&opts)?;
    let mut kpis = kpis_of(&results[0].rows);
    let pallet_opts = pallets::Options {
        preset: pallets::PresetConfig::of(pallets::Preset::Ci),
        seed,
        out: out.join("pallets"),
        progress,
    };
    kpis.extend(pallet_kpis(&pallets::run(&pallet_opts)?.headline));
    Ok(kpis)
}

/// One KPI outside its tolerance (or missing, or undefined).
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// KPI name.
    pub name: String,
    /// What is wrong.
    pub reason: String,
}

/// Compares measured KPIs with the baseline.
pub fn compare(baseline: &Baseline, measured: &BTreeMap<String, Option<f64>>) -> Vec<Failure> {
    let mut out = Vec::new();
    for (name, kpi) in &baseline.kpis {
        let reason = match measured.get(name) {
            None => Some("not measured by this run".to_string()),
            Some(None) => Some(format!("undefined, baseline {}", kpi.value)),
            Some(Some(v)) if (v - kpi.value).abs() > kpi.tolerance => Some(format!(
                "{v:.4} outside {:.4} ± {} (off by {:+.4})",
                kpi.value,
                kpi.tolerance,
                v - kpi.value
            )),
            Some(Some(_)) => None,
        };
        if let Some(reason) = reason {
            out.push(Failure { name: name.clone(), reason });
        }
    }
    // A KPI undefined now and absent from the baseline (undefined when it was written) is fine.
    for (name, _) in measured.iter().filter(|(n, v)| v.is_some() && !baseline.kpis.contains_key(*n))
    {
        out.push(Failure { name: name.clone(), reason: "measured but not in the baseline".into() });
    }
    out
}

/// A baseline from measured KPIs (undefined ones are left out).
pub fn baseline_of(seed: u64, measured: &BTreeMap<String, Option<f64>>) -> Baseline {
    let kpis = measured
        .iter()
        .filter_map(|(name, v)| {
            let kind = name.rsplit('.').next().unwrap_or_default();
            v.map(|value| (name.clone(), Kpi { value, tolerance: tolerance_of(kind) }))
        })
        .collect();
    Baseline {
        about: "KPIs of `scanbench experiment petra-bootstrap --preset ci` (published models off) \
                and `scanbench experiment pallets --preset ci`, rewritten by `scanbench kpi \
                update`. The runs are deterministic: on CI's machine the values repeat exactly. \
                Tolerances (absolute) absorb other CPUs and compilers: MCC and MOTA 0.10 (about \
                one of the 25 recordings changing its outcome), AP@0.3 and IDF1 0.05, false \
                positives 3; pallets: detector AP@0.5 0.10 (36 held-out scans), k-fold accuracy \
                0.05, confirmed share 0.12 (one of 9 pallets), mean confirmation frame 1, false \
                tracks 4, mean pose error at confirmation 2 cm (one pallet 20 cm off)."
            .into(),
        seed,
        kpis,
    }
}

/// Reads a baseline file.
pub fn read_baseline(path: &Path) -> anyhow::Result<Baseline> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("{}: not a KPI baseline", path.display()))
}

/// Where the committed baseline lives.
pub fn default_baseline_path() -> PathBuf {
    crate::cli::experiment::workspace_root().join("results/kpi/baseline.toml")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Baseline {
        let m = BTreeMap::from([
            ("petra_bootstrap.CNN_KIO.mcc".to_string(), Some(-0.25)),
            ("petra_bootstrap.CNN_KIO.fp".to_string(), Some(10.0)),
            ("petra_bootstrap.CNN_KIO.idf1".to_string(), None),
        ]);
        baseline_of(0, &m)
    }

    #[test]
    fn baseline_round_trips_through_toml_and_skips_undefined() {
        let b = base();
        assert_eq!(b.kpis.len(), 2);
        assert_eq!(b.kpis["petra_bootstrap.CNN_KIO.fp"].tolerance, 3.0);
        let text = toml::to_string(&b).unwrap();
        assert_eq!(toml::from_str::<Baseline>(&text).unwrap(), b);
        assert!(toml::from_str::<Baseline>("about = 1").is_err());
    }

    #[test]
    fn compare_names_each_failing_kpi() {
        let b = base();
        let ok = BTreeMap::from([
            ("petra_bootstrap.CNN_KIO.mcc".to_string(), Some(-0.16)),
            ("petra_bootstrap.CNN_KIO.fp".to_string(), Some(13.0)),
        ]);
        assert!(compare(&b, &ok).is_empty(), "within tolerance on both");
        let bad = BTreeMap::from([
            ("petra_bootstrap.CNN_KIO.mcc".to_string(), Some(-0.36)),
            ("petra_bootstrap.CNN_KIO.new".to_string(), Some(1.0)),
        ]);
        let f = compare(&b, &bad);
        let names: Vec<&str> = f.iter().map(|x| x.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "petra_bootstrap.CNN_KIO.fp",
                "petra_bootstrap.CNN_KIO.mcc",
                "petra_bootstrap.CNN_KIO.new"
            ]
        );
        assert!(f[1].reason.contains("outside"), "{}", f[1].reason);
        let undefined = BTreeMap::from([("petra_bootstrap.CNN_KIO.mcc".to_string(), None)]);
        assert!(compare(&b, &undefined).iter().any(|x| x.reason.contains("undefined")));
        // Undefined in the baseline (so left out) and undefined again: not a failure.
        let still = BTreeMap::from([
            ("petra_bootstrap.CNN_KIO.mcc".to_string(), Some(-0.25)),
            ("petra_bootstrap.CNN_KIO.fp".to_string(), Some(10.0)),
            ("petra_bootstrap.CNN_KIO.idf1".to_string(), None),
        ]);
        assert!(compare(&b, &still).is_empty());
    }
}
