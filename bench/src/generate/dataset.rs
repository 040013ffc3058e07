//! Whole datasets: generation (parallel, resumable, sharded), the manifest, and merging shards.

use super::FORMAT;
use super::load::{LoadError, verify};
use super::write::{hex, write_recording};
use anyhow::{Context as _, bail};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use rayon::prelude::*;
use scanbench_sim::scenario::recipe::{Overrides, Recipe};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A slice `index` of `count` (0-based): the recordings `i` with `i % count == index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardInfo {
    /// This shard, `0..count`.
    pub index: u32,
    /// Number of shards.
    pub count: u32,
}

/// `--shard I/N` (1-based `I` as job arrays count, or 0-based with `--shard-base 0`): parsed
/// into a [`ShardInfo`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard(pub ShardInfo);

impl std::str::FromStr for Shard {
    type Err = String;
    /// `I/N` with `0 <= I < N`.
    fn from_str(s: &str) -> Result<Self, String> {
        let (i, n) = s.split_once('/').ok_or_else(|| format!("`{s}`: expected I/N"))?;
        let index: u32 = i.trim().parse().map_err(|_| format!("`{s}`: bad shard index"))?;
        let count: u32 = n.trim().parse().map_err(|_| format!("`{s}`: bad shard count"))?;
        if count == 0 || index >= count {
            return Err(format!("`{s}`: need 0 <= I < N"));
        }
        Ok(Shard(ShardInfo { index, count }))
    }
}

/// One recording in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestEntry {
    /// Directory name.
    pub name: String,
    /// Index in the dataset.
    pub index: u32,
    /// Frames.
    pub frames: u32,
    /// sha256 of its `recording.json` (which holds the digests of its files).
    pub recording_sha256: String,
    /// sha256 of each data file.
    pub files: BTreeMap<String, String>,
}

/// `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: String,
    /// `scanbench <version>`.
    pub generator: String,
    /// The recipe, in full.
    pub recipe: Recipe,
    /// Dataset seed.
    pub seed: u64,
    /// Size overrides.
    pub overrides: Overrides,
    /// Recordings of the whole dataset.
    pub recordings_total: u32,
    /// Set for a shard; absent for a whole (or merged) dataset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardInfo>,
    /// Frames in the recordings listed here.
    pub frames: u64,
    /// The recordings of this directory, by index.
    pub recordings: Vec<ManifestEntry>,
}

impl Manifest {
    /// Reads `dir/manifest.json`.
    pub fn read(dir: &Path) -> anyhow::Result<Manifest> {
        let path = dir.join("manifest.json");
        let text = std::fs::read_to_string(&path).with_context(|| format!("{}", path.display()))?;
        let m: Manifest = serde_json::from_str(&text)
            .with_context(|| format!("{}: malformed", path.display()))?;
        if m.format != FORMAT {
            bail!("{}: format `{}`, expected `{FORMAT}`", path.display(), m.format);
        }
        Ok(m)
    }

    fn write(&self, dir: &Path) -> anyhow::Result<()> {
        let json = serde_json::to_string_pretty(self)? + "\n";
        let tmp = dir.join(".manifest.json.tmp");
        std::fs::write(&tmp, json)?;
        std::fs::rename(&tmp, dir.join("manifest.json"))?;
        Ok(())
    }

    fn same_dataset(&self, other: &Manifest) -> bool {
        self.recipe == other.recipe
            && self.seed == other.seed
            && self.overrides == other.overrides
            && self.recordings_total == other.recordings_total
    }
}

/// What to generate.
#[derive(Debug, Clone)]
pub struct GenerateOptions {
    /// The recipe.
    pub recipe: Recipe,
    /// Dataset seed.
    pub seed: u64,
    /// Size overrides.
    pub overrides: Overrides,
    /// Only this slice.
    pub shard: Option<ShardInfo>,
    /// Output directory (created).
    pub out: PathBuf,
    /// Worker threads (`None`: rayon's default).
    pub threads: Option<usize>,
    /// Show progress bars.
    pub progress: bool,
}

fn entry_of(dir: &Path, meta: &super::RecordingMeta) -> anyhow::Result<ManifestEntry> {
    let bytes = std::fs::read(dir.join("recording.json"))?;
    Ok(ManifestEntry {
        name: meta.name.clone(),
        index: meta.index,
        frames: meta.frames,
        recording_sha256: hex(&Sha256::digest(&bytes)),
        files: meta.files.clone(),
    })
}

/// Generates (or resumes) the dataset; returns its manifest. Every scenario is validated
/// before anything is written. Complete recordings whose digests verify and whose scenario is
/// the expected one are kept; anything else in their place is regenerated.
pub fn generate(opts: &GenerateOptions) -> anyhow::Result<Manifest> {
    let total = opts.recipe.recording_count(opts.overrides);
    let indices: Vec<u32> =
        (0..total).filter(|i| opts.shard.is_none_or(|s| i % s.count == s.index)).collect();
    let scenarios = indices
        .iter()
        .map(|&i| {
            let s = opts.recipe.scenario(opts.seed, i, opts.overrides)?;
            s.resolve().with_context(|| format!("recording {i} ({})", s.name))?;
            Ok(s)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut manifest = Manifest {
        format: FORMAT.to_string(),
        generator: format!("scanbench {}", env!("CARGO_PKG_VERSION")),
        recipe: opts.recipe.clone(),
        seed: opts.seed,
        overrides: opts.overrides,
        recordings_total: total,
        shard: opts.shard,
        frames: 0,
        recordings: Vec::new(),
    };
    std::fs::create_dir_all(&opts.out).with_context(|| format!("{}", opts.out.display()))?;
    if opts.out.join("manifest.json").exists() {
        let old = Manifest::read(&opts.out)?;
        if !old.same_dataset(&manifest) || old.shard != manifest.shard {
            bail!(
                "{} already holds a different dataset (recipe, seed, sizes or shard)",
                opts.out.display()
            );
        }
    }
    let frames_total: u64 = scenarios.iter().map(|s| u64::from(s.frames.unwrap_or(0))).sum();
    let bars = MultiProgress::new();
    let (rec_bar, frame_bar) = if opts.progress {
        let style =
            ProgressStyle::with_template("{prefix:>10} [{bar:40}] {pos}/{len} {per_sec} eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar());
        let r = bars.add(
            ProgressBar::new(scenarios.len() as u64)
                .with_style(style.clone())
                .with_prefix("recordings"),
        );
        let f = bars.add(ProgressBar::new(frames_total).with_style(style).with_prefix("frames"));
        (r, f)
    } else {
        (ProgressBar::hidden(), ProgressBar::hidden())
    };
    let work = || {
        scenarios
            .par_iter()
            .zip(indices.par_iter())
            .map(|(scenario, &index)| {
                let name = scenario.name.clone();
                let final_dir = opts.out.join(&name);
                let tmp = opts.out.join(format!(".tmp-{name}"));
                if tmp.exists() {
                    std::fs::remove_dir_all(&tmp)?;
                }
                if final_dir.exists() {
                    match verify(&final_dir) {
                        Ok(meta) if meta.scenario == *scenario && meta.index == index => {
                            frame_bar.inc(u64::from(meta.frames));
                            rec_bar.inc(1);
                            return entry_of(&final_dir, &meta);
                        }
                        _ => std::fs::remove_dir_all(&final_dir)?,
                    }
                }
                std::fs::create_dir_all(&tmp)?;
                let meta = write_recording(scenario, &name, index, &tmp, || frame_bar.inc(1))
                    .with_context(|| format!("recording {index} ({name})"))?;
                std::fs::rename(&tmp, &final_dir)?;
                rec_bar.inc(1);
                entry_of(&final_dir, &meta)
            })
            .collect::<anyhow::Result<Vec<_>>>()
    };
    let entries = match opts.threads {
        Some(n) => rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).build()?.install(work)?,
        None => work()?,
    };
    rec_bar.finish_and_clear();
    frame_bar.finish_and_clear();
    manifest.frames = entries.iter().map(|e| u64::from(e.frames)).sum();
    manifest.recordings = entries;
    manifest.write(&opts.out)?;
    Ok(manifest)
}

/// Joins shard directories into `out`, which then holds exactly what one run would have
/// written (recordings copied, manifest byte-identical). Every recording is verified first.
pub fn merge(shards: &[PathBuf], out: &Path) -> anyhow::Result<Manifest> {
    let Some(first) = shards.first() else { bail!("no shard directories given") };
    let manifests = shards.iter().map(|d| Manifest::read(d)).collect::<anyhow::Result<Vec<_>>>()?;
    let base = &manifests[0];
    let mut by_index: BTreeMap<u32, (PathBuf, ManifestEntry)> = BTreeMap::new();
    for (dir, m) in shards.iter().zip(&manifests) {
        if !m.same_dataset(base) {
            bail!("{} and {} are shards of different datasets", first.display(), dir.display());
        }
        for e in &m.recordings {
            let src = dir.join(&e.name);
            verify(&src).map_err(|err: LoadError| anyhow::anyhow!(err))?;
            if let Some((other, _)) = by_index.insert(e.index, (src.clone(), e.clone()))
                && other != src
            {
                bail!("recording {} is in both {} and {}", e.index, other.display(), src.display());
            }
        }
    }
    let missing: Vec<u32> =
        (0..base.recordings_total).filter(|i| !by_index.contains_key(i)).collect();
    if !missing.is_empty() {
        bail!("the shards lack recordings {missing:?} of {}", base.recordings_total);
    }
    std::fs::create_dir_all(out)?;
    for (src, e) in by_index.values() {
        let dst = out.join(&e.name);
        if dst.exists() {
            if verify(&dst).is_ok_and(|m| m.files == e.files) {
                continue;
            }
            std::fs::remove_dir_all(&dst)?;
        }
        let tmp = out.join(format!(".tmp-{}", e.name));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp)?;
        }
        std::fs::create_dir_all(&tmp)?;
        for f in super::FILES.iter().chain(["recording.json"].iter()) {
            std::fs::copy(src.join(f), tmp.join(f))?;
        }
        std::fs::rename(&tmp, &dst)?;
    }
    let recordings: Vec<ManifestEntry> = by_index.into_values().map(|(_, e)| e).collect();
    let merged = Manifest {
        shard: None,
        frames: recordings.iter().map(|e| u64::from(e.frames)).sum(),
        recordings,
        ..base.clone()
    };
    merged.write(out)?;
    Ok(merged)
}
