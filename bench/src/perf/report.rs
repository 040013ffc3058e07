//! `scanbench perf report`: the latest criterion results (`target/criterion/**/new/`) as
//! `results/perf/latest.md` (median, p95 of the per-iteration sample times, throughput) with
//! the ratio to the previous committed run (`results/perf/latest.json`, rewritten).

use crate::experiment::petra_bootstrap::report::write_atomic;
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One benchmark's latest numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchResult {
    /// `group/function/value`.
    pub id: String,
    /// Criterion group.
    pub group: String,
    /// Median, nanoseconds per iteration.
    pub median_ns: f64,
    /// 95th percentile of the sample means, nanoseconds per iteration.
    pub p95_ns: Option<f64>,
    /// Elements per iteration when the bench sets a throughput.
    pub elements: Option<u64>,
}

#[derive(Deserialize)]
struct BenchmarkJson {
    group_id: String,
    full_id: String,
    throughput: Option<serde_json::Value>,
}

#[derive(Deserialize)]
struct Estimate {
    point_estimate: f64,
}

#[derive(Deserialize)]
struct Estimates {
    median: Estimate,
}

#[derive(Deserialize)]
struct Sample {
    iters: Vec<f64>,
    times: Vec<f64>,
}

fn find_new_dirs(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let p = entry?.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n == "new") && p.join("estimates.json").exists() {
                out.push(p);
            } else {
                find_new_dirs(&p, out)?;
            }
        }
    }
    Ok(())
}

fn read_json<T: serde::de::DeserializeOwned>(p: &Path) -> anyhow::Result<T> {
    let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not criterion output", p.display()))
}

/// Results measured more than this long before the newest are left out as stale: criterion
/// keeps the folders of benchmarks that were renamed or removed from the suite.
pub const STALE_AFTER: std::time::Duration = std::time::Duration::from_secs(24 * 3600);

/// Every benchmark under `criterion_dir`, sorted by id. A directory without results is an
/// error that says how to make some.
pub fn collect(criterion_dir: &Path) -> anyhow::Result<Vec<BenchResult>> {
    Ok(collect_fresh(criterion_dir)?.0)
}

/// [`collect`]'s results, without those measured more than [`STALE_AFTER`] before the newest;
/// the ids of the stale ones second.
pub fn collect_fresh(criterion_dir: &Path) -> anyhow::Result<(Vec<BenchResult>, Vec<String>)> {
    let all = collect_all(criterion_dir)?;
    let newest = all.iter().filter_map(|(_, t)| *t).max();
    let (mut fresh, mut stale) = (Vec::new(), Vec::new());
    for (r, t) in all {
        match (newest, t) {
            (Some(n), Some(t)) if n.duration_since(t).unwrap_or_default() > STALE_AFTER => {
                stale.push(r.id);
            }
            _ => fresh.push(r),
        }
    }
    Ok((fresh, stale))
}

fn collect_all(
    criterion_dir: &Path,
) -> anyhow::Result<Vec<(BenchResult, Option<std::time::SystemTime>)>> {
    let mut dirs = Vec::new();
    find_new_dirs(criterion_dir, &mut dirs).with_context(|| {
        format!("{}: no criterion output (run `cargo bench` first)", criterion_dir.display())
    })?;
    anyhow::ensure!(
        !dirs.is_empty(),
        "{}: no criterion results (run `cargo bench` first)",
        criterion_dir.display()
    );
    let mut out = Vec::new();
    for d in dirs {
        let b: BenchmarkJson = read_json(&d.join("benchmark.json"))?;
        let e: Estimates = read_json(&d.join("estimates.json"))?;
        let p95_ns = read_json::<Sample>(&d.join("sample.json")).ok().and_then(|s| {
            let mut per: Vec<f64> = s
                .iters
                .iter()
                .zip(&s.times)
                .filter(|(i, _)| **i > 0.0)
                .map(|(i, t)| t / i)
                .collect();
            per.sort_by(f64::total_cmp);
            (!per.is_empty())
                .then(|| per[((per.len() as f64 * 0.95).ceil() as usize).clamp(1, per.len()) - 1])
        });
        let elements =
            b.throughput.as_ref().and_then(|t| t.get("Elements")).and_then(|v| v.as_u64());
        let measured = std::fs::metadata(d.join("estimates.json")).and_then(|m| m.modified()).ok();
        out.push((
            BenchResult {
                id: b.full_id,
                group: b.group_id,
                median_ns: e.median.point_estimate,
                p95_ns,
                elements,
            },
            measured,
        ));
    }
    out.sort_by(|a, b| a.0.id.cmp(&b.0.id));
    Ok(out)
}

fn time(ns: f64) -> String {
    match ns {
        n if n >= 1e9 => format!("{:.2} s", n / 1e9),
        n if n >= 1e6 => format!("{:.2} ms", n / 1e6),
        n if n >= 1e3 => format!("{:.2} µs", n / 1e3),
        n => format!("{n:.0} ns"),
    }
}

/// The Markdown table, with ratios to `previous` (median now ÷ median then).
pub fn markdown(results: &[BenchResult], previous: &BTreeMap<String, f64>, header: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Latest criterion run (`scanbench perf report`)\n\n{header}\n");
    let mut group = "";
    for r in results {
        if r.group != group {
            group = &r.group;
            let _ = writeln!(
                s,
                "\n## `{group}`\n\n| benchmark | median | p95 | throughput | ÷ previous |\n| --- | ---: | ---: | ---: | ---: |"
            );
        }
        let thr = r.elements.map_or("—".into(), |e| per_second(e as f64 / r.median_ns * 1e9));
        let ratio =
            previous.get(&r.id).map_or("new".into(), |p| format!("{:.2}×", r.median_ns / p));
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {} | {} |",
            r.id,
            time(r.median_ns),
            r.p95_ns.map_or("—".into(), time),
            thr,
            ratio
        );
    }
    s
}

/// Writes `latest.md` and `latest.json` into `out` from `criterion_dir`; returns the count.
pub fn write(criterion_dir: &Path, out: &Path, header: &str) -> anyhow::Result<usize> {
    let (results, stale) = collect_fresh(criterion_dir)?;
    let header = if stale.is_empty() {
        header.to_string()
    } else {
        format!(
            "{header}\n\nLeft out, measured more than a day before the rest (criterion keeps \
             the folders of renamed or removed benchmarks): {}.",
            stale.iter().map(|s| format!("`{s}`")).collect::<Vec<_>>().join(", ")
        )
    };
    let header = header.as_str();
    let json = out.join("latest.json");
    let previous: BTreeMap<String, f64> = if json.exists() {
        let old: Vec<BenchResult> = read_json(&json)?;
        old.into_iter().map(|r| (r.id, r.median_ns)).collect()
    } else {
        BTreeMap::new()
    };
    std::fs::create_dir_all(out)?;
    write_atomic(&out.join("latest.md"), markdown(&results, &previous, header).as_bytes())?;
    write_atomic(&json, serde_json::to_string_pretty(&results)?.as_bytes())?;
    Ok(results.len())
}

/// Elements per second with a unit that keeps three significant digits or so (`85.3 /s`,
/// `12.4 k/s`, `500.0 M/s`): images per second and beams per second share the column.
fn per_second(rate: f64) -> String {
    match rate {
        r if r >= 1e9 => format!("{:.1} G/s", r / 1e9),
        r if r >= 1e6 => format!("{:.1} M/s", r / 1e6),
        r if r >= 1e3 => format!("{:.1} k/s", r / 1e3),
        r => format!("{r:.1} /s"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_keep_their_digits() {
        assert_eq!(per_second(85.26), "85.3 /s");
        assert_eq!(per_second(12_400.0), "12.4 k/s");
        assert_eq!(per_second(5e8), "500.0 M/s");
        assert_eq!(per_second(2.5e9), "2.5 G/s");
    }

    #[test]
    fn reads_criterion_layout_and_reports_ratios() {
        let dir = std::env::temp_dir().join(format!("scanbench-perf-{}", std::process::id()));
        let new = dir.join("crit/g/f_1/new");
        std::fs::create_dir_all(&new).unwrap();
        std::fs::write(new.join("benchmark.json"), r#"{"group_id":"g","function_id":"f","value_str":"1","throughput":{"Elements":1000},"full_id":"g/f/1","directory_name":"g/f_1","title":"g/f/1"}"#).unwrap();
        std::fs::write(
            new.join("estimates.json"),
            r#"{"median":{"point_estimate":2000.0,"standard_error":1.0}}"#,
        )
        .unwrap();
        std::fs::write(new.join("sample.json"), r#"{"sampling_mode":"Flat","iters":[2.0,2.0,2.0,2.0],"times":[3000.0,4000.0,5000.0,9000.0]}"#).unwrap();
        let results = collect(&dir.join("crit")).unwrap();
        assert_eq!(results.len(), 1);
        assert_eq!(results[0].p95_ns, Some(4500.0));
        let md = markdown(&results, &BTreeMap::from([("g/f/1".to_string(), 1000.0)]), "h");
        assert!(md.contains("| `g/f/1` | 2.00 µs | 4.50 µs | 500.0 M/s | 2.00× |"), "{md}");
        // A second benchmark measured two days earlier is left out as stale.
        let old = dir.join("crit/g/old_1/new");
        std::fs::create_dir_all(&old).unwrap();
        for f in ["benchmark.json", "estimates.json", "sample.json"] {
            let text = std::fs::read_to_string(new.join(f)).unwrap().replace("g/f/1", "g/old/1");
            std::fs::write(old.join(f), text).unwrap();
        }
        let two_days = std::time::Duration::from_secs(48 * 3600);
        let then = std::fs::metadata(new.join("estimates.json")).unwrap().modified().unwrap();
        std::fs::File::options()
            .write(true)
            .open(old.join("estimates.json"))
            .unwrap()
            .set_modified(then - two_days)
            .unwrap();
        let (fresh, stale) = collect_fresh(&dir.join("crit")).unwrap();
        assert_eq!(fresh.iter().map(|r| r.id.as_str()).collect::<Vec<_>>(), ["g/f/1"]);
        assert_eq!(stale, ["g/old/1"]);
        assert_eq!(collect(&dir.join("crit")).unwrap().len(), 1);
        let err = collect(&dir.join("missing")).unwrap_err().to_string();
        assert!(err.contains("cargo bench"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
