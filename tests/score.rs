//! Scoring end to end: a hand-made ground truth / tracker pair exported as MOTChallenge-style
//! files, scored through the library and through the `scanbench score` binary.
//!
//! The fixture: person 1 at (0, 0) and person 2 at (5, 0) for frames 1-4. The tracker follows
//! person 1 0.5 m off as id 7 (frames 1-2) then id 8 (frames 3-4): one IDSW. It follows person 2
//! exactly as id 9 in frames 1, 2 and 4; in frame 3 it reports a far false positive (id 10)
//! instead: one FN, one FP, one fragmentation.

use scanbench::score::motchallenge::{
    IdRule, ground_truth_rows, read_file, rows_to_sequence, write_file,
};
use scanbench::score::report::score_tracking;
use scanbench::score::{TrackedPoint, TrackingConfig};
use std::path::{Path, PathBuf};
use std::process::Command;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("scanbench-score-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes the fixture; returns (gt path, hyp path).
fn write_fixture(tag: &str) -> (PathBuf, PathBuf) {
    let d = dir();
    let (gt_path, hyp_path) = (d.join(format!("{tag}_gt.txt")), d.join(format!("{tag}_hyp.txt")));
    let mut gt = Vec::new();
    let mut hyp = Vec::new();
    for frame in 1..=4u64 {
        gt.extend(ground_truth_rows(
            frame,
            &[TrackedPoint::new(1, 0.0, 0.0), TrackedPoint::new(2, 5.0, 0.0)],
        ));
        let id1 = if frame <= 2 { 7 } else { 8 };
        let p2 = if frame == 3 {
            TrackedPoint::new(10, 20.0, 0.0)
        } else {
            TrackedPoint::new(9, 5.0, 0.0)
        };
        let tracks = [TrackedPoint::new(id1, 0.5, 0.0), p2];
        hyp.extend(ground_truth_rows(frame, &tracks).into_iter().map(|mut r| {
            r.score = 0.9;
            r
        }));
    }
    write_file(&gt_path, &gt).unwrap();
    write_file(&hyp_path, &hyp).unwrap();
    (gt_path, hyp_path)
}

fn score_files(
    gt: &Path,
    hyp: &Path,
    match_distance_m: f64,
) -> scanbench::score::report::TrackingReport {
    let gt = read_file(gt, IdRule::Required).unwrap();
    let hyp = read_file(hyp, IdRule::Required).unwrap();
    let seq = rows_to_sequence("fixture", &gt, &hyp).unwrap();
    score_tracking(&[seq], &TrackingConfig::with_match_distance_m(match_distance_m)).unwrap()
}

#[test]
fn library_scores_exported_files() {
    let (gt, hyp) = write_fixture("lib");
    let r = score_files(&gt, &hyp, 1.0);
    let c = &r.combined;
    let k = &c.counts.clear;
    assert_eq!((k.tp, k.fp, k.fn_, k.idsw, k.frag, k.mt, k.pt, k.ml), (7, 1, 1, 1, 1, 1, 1, 0));
    assert_eq!(c.clear.mota, Some((7.0 - 1.0 - 1.0) / 8.0));
    assert_eq!(c.clear.motp_m, Some((4.0 * 0.5) / 7.0));
    // Global id assignment: (1, 7) or (1, 8) for 2 frames, (2, 9) for 3 frames.
    assert_eq!(c.counts.identity.idtp, 5);
    assert_eq!(c.identity.idf1, Some(5.0 / (5.0 + 0.5 * 3.0 + 0.5 * 3.0)));
    // At 0.4 m the 0.5 m-off track of person 1 no longer matches.
    let tight = score_files(&gt, &hyp, 0.4);
    assert_eq!(tight.combined.clear.mota, Some((3.0 - 5.0 - 0.0) / 8.0));
    assert_eq!(tight.match_distance_m, 0.4);
}

#[test]
fn cli_prints_json_and_markdown() {
    let (gt, hyp) = write_fixture("cli");
    let out = dir().join("cli_metrics.json");
    let run = |extra: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_scanbench"))
            .arg("score")
            .arg("--gt")
            .arg(&gt)
            .arg("--hyp")
            .arg(&hyp)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let json: serde_json::Value =
        serde_json::from_str(&run(&["--out", out.to_str().unwrap()])).unwrap();
    assert_eq!(json["match_distance_m"], 1.0);
    assert_eq!(json["combined"]["clear"]["mota"], 5.0 / 8.0);
    assert_eq!(json["combined"]["identity"]["idf1"], 5.0 / 8.0);
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(saved, json);
    let md = run(&["--format", "md", "--threshold-m", "0.4"]);
    assert!(md.contains("d <= 0.4 m"), "{md}");
    assert!(md.contains("| -25.00 |"), "{md}"); // MOTA = -2/8
}

#[test]
fn cli_reports_malformed_input_with_line_and_column() {
    let (gt, _) = write_fixture("bad");
    let bad = dir().join("bad_hyp.txt");
    std::fs::write(&bad, "1,7,0.5,0,0.9\n2,7,oops,0,0.9\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_scanbench"))
        .args(["score", "--gt"])
        .arg(&gt)
        .arg("--hyp")
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad_hyp.txt:2: column 3"), "{err}");
}
