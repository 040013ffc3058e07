use super::*;
use scanbench_sim::record::Simulator;
use scanbench_sim::scenario::recipe::{Overrides, Recipe};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("scanbench-gen-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn opts(out: &Path, shard: Option<ShardInfo>, threads: usize) -> GenerateOptions {
    GenerateOptions {
        recipe: Recipe::builtin("petra_v1").unwrap(),
        seed: 42,
        overrides: Overrides { recordings: Some(4), frames_per_recording: Some(3) },
        shard,
        out: out.to_path_buf(),
        threads: Some(threads),
        progress: false,
    }
}

/// Every file under `dir`, relative path → bytes.
fn tree(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let rel = p.file_name().unwrap().to_string_lossy().to_string();
        if p.is_dir() {
            for (k, v) in tree(&p) {
                out.insert(format!("{rel}/{k}"), v);
            }
        } else {
            out.insert(rel, std::fs::read(&p).unwrap());
        }
    }
    out
}

#[test]
fn round_trip_gives_back_the_simulated_frames() {
    let out = tmp("roundtrip");
    let o = opts(&out, None, 1);
    let m = generate(&o).unwrap();
    assert_eq!(m.recordings.len(), 4);
    assert_eq!(m.frames, 12);
    let s = o.recipe.scenario(42, 1, o.overrides).unwrap();
    let want: Vec<_> = Simulator::new(&s).unwrap().map(|f| f.unwrap()).collect();
    let got = Recording::load(&out.join(&s.name)).unwrap();
    assert_eq!(got.meta.scenario, s);
    assert_eq!(got.frames, want);
    assert!(want.iter().all(|f| !f.rtls.is_empty()), "petra_v1 people carry tags");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn same_seed_is_byte_identical_whatever_the_threads_and_shards() {
    let one = tmp("one");
    let two = tmp("two");
    generate(&opts(&one, None, 1)).unwrap();
    generate(&opts(&two, None, 2)).unwrap();
    let reference = tree(&one);
    assert_eq!(reference, tree(&two), "1 vs 2 threads");
    let shards: Vec<PathBuf> = (0..4)
        .map(|i| {
            let d = tmp(&format!("shard{i}"));
            generate(&opts(&d, Some(ShardInfo { index: i, count: 4 }), 1)).unwrap();
            d
        })
        .collect();
    let merged = tmp("merged");
    merge(&shards, &merged).unwrap();
    assert_eq!(reference, tree(&merged), "4 shards merged == one run (manifest included)");
    assert!(merge(&shards[..3], &tmp("partial")).unwrap_err().to_string().contains("lack"));
    for d in shards.iter().chain([&one, &two, &merged]) {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn corrupt_or_truncated_files_are_detected() {
    let out = tmp("corrupt");
    let m = generate(&opts(&out, None, 1)).unwrap();
    let dir = out.join(&m.recordings[0].name);
    let scans = dir.join("scans.csv");
    let text = std::fs::read_to_string(&scans).unwrap();
    std::fs::write(&scans, &text[..text.len() - 10]).unwrap();
    let e = Recording::load(&dir).unwrap_err();
    assert!(matches!(e, LoadError::Digest { .. }), "{e}");
    assert!(e.to_string().contains("scans.csv"));
    // A bad row with a matching digest (a hand-edited file) is reported by line.
    let people = dir.join("people.csv");
    std::fs::write(&scans, &text).unwrap();
    let bad = std::fs::read_to_string(&people).unwrap().replacen("\n0,", "\n0,x", 1);
    std::fs::write(&people, &bad).unwrap();
    let meta_path = dir.join("recording.json");
    let mut meta: RecordingMeta =
        serde_json::from_str(&std::fs::read_to_string(&meta_path).unwrap()).unwrap();
    use sha2::Digest as _;
    meta.files.insert("people.csv".into(), write::hex(&sha2::Sha256::digest(bad.as_bytes())));
    std::fs::write(&meta_path, serde_json::to_string(&meta).unwrap()).unwrap();
    let e = Recording::load(&dir).unwrap_err().to_string();
    assert!(e.contains("people.csv:2") && e.contains("cannot parse"), "{e}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn interrupted_runs_resume_and_half_written_recordings_are_redone() {
    let out = tmp("resume");
    let o = opts(&out, None, 1);
    let m = generate(&o).unwrap();
    let reference = tree(&out);
    // Simulate an interruption: a half-written temp dir, a recording missing its
    // recording.json and a recording with a corrupt file.
    std::fs::create_dir_all(out.join(".tmp-petra_v1_0003")).unwrap();
    std::fs::write(out.join(".tmp-petra_v1_0003/scans.csv"), "frame\n").unwrap();
    std::fs::remove_file(out.join(&m.recordings[1].name).join("recording.json")).unwrap();
    std::fs::write(out.join(&m.recordings[2].name).join("rtls.csv"), "junk").unwrap();
    std::fs::remove_file(out.join("manifest.json")).unwrap();
    generate(&o).unwrap();
    assert_eq!(reference, tree(&out), "resumed run == clean run, no temp dirs left");
    // A different dataset in the same directory is refused.
    let mut other = o.clone();
    other.seed = 43;
    assert!(generate(&other).unwrap_err().to_string().contains("different dataset"));
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn bad_scenarios_are_rejected_before_anything_is_written() {
    let out = tmp("bad");
    let src = r#"
name = "bad"
recordings = 3
frames_per_recording = 2
[generator]
kind = "fixed"
scene = "leon_home_corridor"
sensor = { preset = "urg-04lx", mount = "front_laser" }
list = [
  { mount = "x0_3", standing_at = ["p1"] },
  { mount = "x0_3", standing_at = ["p99"] },
  { mount = "x0_3", standing_at = [] },
]
"#;
    let mut o = opts(&out, None, 1);
    o.recipe = Recipe::from_toml_str(src, "bad.toml").unwrap();
    o.overrides = Overrides::default();
    let e = format!("{:#}", generate(&o).unwrap_err());
    assert!(e.contains("recording 1") && e.contains("unknown waypoint `p99`"), "{e}");
    assert!(!out.exists(), "nothing may be written");
}

#[test]
fn shard_syntax() {
    assert_eq!("1/4".parse::<Shard>().unwrap().0, ShardInfo { index: 1, count: 4 });
    assert!("4/4".parse::<Shard>().is_err());
    assert!("1-4".parse::<Shard>().is_err());
    assert!("0/0".parse::<Shard>().is_err());
}
