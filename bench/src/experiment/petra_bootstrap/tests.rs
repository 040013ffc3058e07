//! The experiment's parts on small inputs, and the whole run at a micro size: files written,
//! byte-identical on a second run, undefined KPIs reported as such.

use super::*;
use indicatif::ProgressBar;
use scanbench_detectors::nn::{Dataset, UNetConfig};
use scanbench_detectors::petra::{GridMap, OccupancyConfig, PeopleFrame, PersonEstimate};
use scanbench_types::Point2;

fn micro() -> PresetConfig {
    let mut cfg = PresetConfig::of(Preset::Ci);
    cfg.occupancy = OccupancyConfig::small();
    cfg.unet = UNetConfig::tiny();
    cfg.petra_v1 = SetSize { recordings: Some(8), frames_per_recording: Some(40), stride: 4 };
    cfg.petra_v2 = SetSize { recordings: Some(3), frames_per_recording: Some(20), stride: 4 };
    cfg.corridor_eval = SetSize { recordings: None, frames_per_recording: Some(3), stride: 1 };
    cfg.schedule.epochs = 2;
    cfg.published_models = false;
    cfg
}

fn corridor(frames: u32) -> Vec<RecordingData> {
    let size = SetSize { recordings: None, frames_per_recording: Some(frames), stride: 1 };
    simulate("corridor_eval", 5, size, &ProgressBar::hidden()).unwrap()
}

#[test]
fn sparse_maps_round_trip_and_reject_bad_input() {
    let mut input = GridMap::zeros(4);
    input.set(0, 1, 1.0);
    input.set(3, 3, 1.0);
    let mut target = GridMap::zeros(4);
    target.set(3, 3, 1.0);
    let mut set = SparseMaps::new(4);
    set.push(&input, &target).unwrap();
    assert!(set.push(&GridMap::zeros(8), &target).is_err(), "size mismatch must be an error");
    let (mut x, mut t) = (vec![7.0; 16], vec![7.0; 16]);
    set.write_sample(0, &mut x, &mut t).unwrap();
    assert_eq!(x, input.cells);
    assert_eq!(t, target.cells);
    assert!(set.write_sample(1, &mut x, &mut t).is_err());
    assert_eq!(set.label_fraction(), 1.0 / 16.0);
    assert_eq!(set.input_map(0), input);
}

#[test]
fn simulation_is_deterministic_across_thread_counts() {
    let size = SetSize { recordings: Some(3), frames_per_recording: Some(12), stride: 3 };
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| simulate("petra_v1", 9, size, &ProgressBar::hidden()).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a, b);
    assert_eq!(a.len(), 3);
    assert!(a.iter().all(|r| r.frames.len() == 4), "every 3rd of 12 frames is kept");
    // KIO tags are carried by the recipe's tagged people, at most two.
    assert!(a.iter().flat_map(|r| &r.frames).all(|f| f.tags_in_laser.len() <= 2));
    assert!(a.iter().flat_map(|r| &r.frames).any(|f| !f.tags_in_laser.is_empty()));
}

/// Reports a fixed list of people (laser frame) on every scan, whatever it sees.
#[derive(Debug, Clone)]
struct Fixed(Vec<Point2>);

impl PeopleDetector for Fixed {
    fn detect(&mut self, _view: &RobotView) -> anyhow::Result<Detected> {
        let people: Vec<PersonEstimate> = self
            .0
            .iter()
            .map(|&position| PersonEstimate { position, legs: None, score: 0.9 })
            .collect();
        let frame = PeopleFrame { legs: vec![], people, unpaired_legs: vec![] };
        let scored = frame.person_detections();
        Ok(Detected { frame, scored })
    }
}

#[test]
fn protocol_counts_a_silent_and_a_phantom_detector() {
    let recs = corridor(3);
    assert_eq!(recs.len(), 25);
    let cfg = EvalConfig::default();
    let silent = evaluate("silent", &Fixed(vec![]), &recs, &cfg).unwrap();
    let c = silent.protocol.confusion;
    assert_eq!((c.tp, c.fp, c.fn_, c.tn), (0, 0, 42, 8), "42 people, 8 empty recordings");
    assert_eq!(silent.protocol.kpis.mcc, None, "MCC undefined without any detection");
    assert_eq!(silent.people_per_empty_frame, Some(0.0));
    // One phantom 20 m behind the laser in every scan: one wrong detection per recording.
    let phantom = evaluate("phantom", &Fixed(vec![Point2::new(-20.0, 0.0)]), &recs, &cfg).unwrap();
    let c = phantom.protocol.confusion;
    assert_eq!((c.tp, c.fp, c.fn_, c.tn), (0, 25, 42, 0));
    assert_eq!(phantom.people_per_empty_frame, Some(1.0));
    assert_eq!(phantom.ap[0].ap, Some(0.0));
}

#[test]
fn kpi_row_of_the_paper_tables() {
    let [(_, kio), (_, boot)] = paper_rows();
    let (k, b) = (kio.kpis(), boot.kpis());
    assert!((k.acc.unwrap() - 25.0 / 62.0).abs() < 1e-12);
    assert!((b.acc.unwrap() - 29.0 / 53.0).abs() < 1e-12);
    assert!((k.mcc.unwrap() - -0.2859).abs() < 5e-5);
    assert!((b.mcc.unwrap() - 0.1852).abs() < 5e-5);
}

#[test]
fn micro_run_writes_a_report_and_repeats_byte_for_byte() {
    let base = std::env::temp_dir().join(format!("scanbench-pb-{}", std::process::id()));
    let run_into = |name: &str, resume: bool| {
        let out = base.join(name);
        let opts = Options {
            preset: micro(),
            seeds: vec![3],
            out: out.clone(),
            petra_models: None,
            progress: false,
            ablation: false,
            resume,
        };
        let res = run(&opts).unwrap();
        (out, res)
    };
    let (a, ra) = run_into("a", false);
    let (b, _) = run_into("b", false);
    // Resuming finds seed 3 complete and reads the same rows back instead of rerunning it.
    let before = std::fs::read(a.join("seed_3/timing.json")).unwrap();
    let (_, resumed) = run_into("a", true);
    assert_eq!(resumed[0].rows, ra[0].rows);
    assert_eq!(std::fs::read(a.join("seed_3/timing.json")).unwrap(), before, "seed was rerun");
    for f in ["kpis.csv", "training.csv", "config.json", "report.md", "recordings_cnn_kio.csv"] {
        let (x, y) = (a.join("seed_3").join(f), b.join("seed_3").join(f));
        let (x, y) = (std::fs::read(&x).unwrap(), std::fs::read(&y).unwrap());
        assert!(!x.is_empty(), "{f} empty");
        assert_eq!(x, y, "{f} differs between identical runs");
    }
    for f in ["kpis.png", "training.png", "pr_0.3m.png", "recordings_cnn_exact.png"] {
        assert!(a.join("seed_3").join(f).is_file(), "{f} missing");
    }
    let names: Vec<&str> = ra[0].rows.iter().map(|r| r.detector.as_str()).collect();
    let seed_report = std::fs::read_to_string(a.join("seed_3/report.md")).unwrap();
    if names.contains(&"CNN_bootstrapping") {
        assert_eq!(names, ["CNN_KIO", "CNN_bootstrapping", "CNN_exact", "geometric baseline"]);
        assert!(a.join("seed_3/recordings_cnn_bootstrapping.png").is_file());
    } else {
        // A micro CNN_KIO may find nobody in petra_v2: the report must say so.
        assert_eq!(names, ["CNN_KIO", "CNN_exact", "geometric baseline"]);
        assert!(seed_report.contains("CNN_bootstrapping not trained"), "{seed_report}");
    }
    let summary = std::fs::read_to_string(a.join("report.md")).unwrap();
    assert!(summary.contains("| CNN_exact |"), "{summary}");
    // Published models were not asked for: the seed report says nothing about them.
    assert!(!seed_report.contains("published"), "{seed_report}");
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn bad_configurations_are_refused() {
    let mut cfg = micro();
    cfg.unet.input_size_px = 128;
    let opts = Options {
        preset: cfg,
        seeds: vec![0],
        out: std::env::temp_dir().join("scanbench-pb-never"),
        petra_models: None,
        progress: false,
        ablation: false,
        resume: false,
    };
    let err = run(&opts).unwrap_err().to_string();
    assert!(err.contains("U-Net input 128 px but occupancy map 64 px"), "{err}");
    let bad = SetSize { recordings: Some(1), frames_per_recording: Some(2), stride: 0 };
    assert!(simulate("petra_v1", 0, bad, &ProgressBar::hidden()).is_err());
    assert!(simulate("no_such_recipe", 0, micro().petra_v1, &ProgressBar::hidden()).is_err());
}

#[test]
fn ablation_tags_scale_the_rtls_error_and_cap_the_count() {
    let size = SetSize { recordings: Some(4), frames_per_recording: Some(30), stride: 3 };
    let recs = simulate("petra_v2", 4, size, &ProgressBar::hidden()).unwrap();
    let frames: Vec<&FrameData> = recs.iter().flat_map(|r| &r.frames).collect();
    let (mut sum, mut n) = (0.0, 0);
    for f in &frames {
        // One tag per person (petra_v2 has 2-4 people, none tagged by the recipe).
        assert_eq!(f.rtls_all.len(), f.truth.people.len());
        assert!(f.tags_in_laser.is_empty(), "petra_v2 people carry no KIO tags");
        for (t, p) in f.rtls_all.iter().zip(&f.truth.people) {
            assert_eq!(t.person, p.id);
            assert!(t.truth_in_laser.dist(p.in_laser) < 1e-9);
            sum += t.error_in_laser.norm();
            n += 1;
        }
        let exact = f.scaled_tags(0.0, usize::MAX);
        assert!(exact.iter().zip(&f.rtls_all).all(|(a, t)| a.dist(t.truth_in_laser) < 1e-12));
        let doubled = f.scaled_tags(2.0, 2);
        assert_eq!(doubled.len(), f.rtls_all.len().min(2));
        for (d, t) in doubled.iter().zip(&f.rtls_all) {
            let err = d.dist(t.truth_in_laser);
            assert!((err - 2.0 * t.error_in_laser.norm()).abs() < 1e-9);
        }
    }
    let mean = sum / n as f64;
    // The model is calibrated to 0.30 m over the whole map; a few recordings sample part of it.
    assert!((0.1..0.6).contains(&mean), "mean RTLS error {mean} m");
}
