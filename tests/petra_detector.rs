//! Issue 5's end-to-end check: a U-Net trained on exact labels of a small `petra_v1` set detects
//! people in *held-out* recordings (another dataset seed), scored per frame at 0.30 m.

use indicatif::ProgressBar;
use scanbench::experiment::petra_bootstrap::{
    FrameRef, PeopleDetector, Preset, PresetConfig, RecordingData, SetSize, exact_set, simulate,
    train_cnn,
};
use scanbench_types::assign::{CostMatrix, assign};

/// Floors for the held-out scores. When the test was written this configuration measured
/// recall 0.236 (TP 39, FN 126) and precision 0.975 (FP 1): PeTra finds few people at the `ci`
/// preset's 4 cm pixels, because the two legs of a person often fall into one blob there (68 of
/// the 126 misses had exactly one leg blob within 0.35 m, which PeTra's pairing cannot make a
/// person of; 53 had none). The floors sit below the measurement so that only a real
/// regression (a broken detector, labeller or trainer, which scores 0) trips them.
const MIN_RECALL: f64 = 0.15;
const MIN_PRECISION: f64 = 0.8;
/// People need this many beams on their legs to count (as in the AP scoring).
const MIN_BEAMS: usize = 5;

fn all_frames(recs: &[RecordingData]) -> Vec<FrameRef> {
    recs.iter()
        .enumerate()
        .flat_map(|(r, rec)| {
            (0..rec.frames.len()).map(move |f| FrameRef { recording: r, frame: f })
        })
        .collect()
}

#[test]
fn unet_on_exact_labels_finds_people_in_held_out_recordings() {
    let mut cfg = PresetConfig::of(Preset::Ci);
    cfg.schedule.epochs = 6;
    let bar = ProgressBar::hidden();
    let size = SetSize { recordings: Some(24), frames_per_recording: Some(60), stride: 4 };
    let train = simulate("petra_v1", 11, size, &bar).unwrap();
    let held_out = simulate("petra_v1", 12, SetSize { recordings: Some(9), ..size }, &bar).unwrap();
    let data = exact_set(&train, &all_frames(&train), &cfg.occupancy).unwrap();
    let cnn = train_cnn("CNN_exact", &data, &cfg, 1, false).unwrap();
    let mut det = scanbench::experiment::petra_bootstrap::cnn_detector(&cnn, &cfg).unwrap();
    let (mut tp, mut fp, mut fn_) = (0usize, 0usize, 0usize);
    for f in held_out.iter().flat_map(|r| &r.frames) {
        let found = det.detect(&f.robot).unwrap().frame.people;
        let people: Vec<_> = f.truth.people.iter().filter(|p| p.leg_beams >= MIN_BEAMS).collect();
        let costs = CostMatrix::from_fn(found.len(), people.len(), |d, p| {
            found[d].position.dist(people[p].in_laser)
        });
        let matched = assign(&costs, 0.30).unwrap().len();
        // Detections of people too occluded to count are neither right nor wrong.
        let hidden: Vec<_> = f.truth.people.iter().filter(|p| p.leg_beams < MIN_BEAMS).collect();
        let near_hidden = found
            .iter()
            .filter(|d| hidden.iter().any(|p| d.position.dist(p.in_laser) <= 0.30))
            .count();
        tp += matched;
        fn_ += people.len() - matched;
        fp += (found.len() - matched).saturating_sub(near_hidden);
    }
    let recall = tp as f64 / (tp + fn_) as f64;
    let precision = tp as f64 / (tp + fp).max(1) as f64;
    println!("held-out: TP {tp} FP {fp} FN {fn_}: recall {recall:.3}, precision {precision:.3}");
    assert!(recall >= MIN_RECALL, "recall {recall:.3} below {MIN_RECALL}");
    assert!(precision >= MIN_PRECISION, "precision {precision:.3} below {MIN_PRECISION}");
}

/// The published PeTra bootstrapping model, through our detector, on *simulated* corridor
/// scans: the one-person recording (person 0.9 m ahead) and an empty one. Skips without
/// `../shared/petra_models`.
#[test]
fn published_model_on_simulated_corridor_scans() {
    use scanbench_detectors::nn::{UNet, UNetConfig};
    use scanbench_detectors::petra::{PetraConfig, PetraDetector};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/petra_models/petra_bootstrapping.safetensors");
    if !path.is_file() {
        eprintln!("skipped: {} not found", path.display());
        return;
    }
    let net = UNet::load_keras(&path, UNetConfig::petra()).unwrap();
    let size = SetSize { recordings: None, frames_per_recording: Some(3), stride: 1 };
    let recs = simulate("corridor_eval", 0, size, &ProgressBar::hidden()).unwrap();
    for cfg in [PetraConfig::corrected(), PetraConfig::original()] {
        let mut det = PetraDetector::new(cfg, net.clone()).unwrap();
        let one = &recs[0].frames[2];
        assert_eq!(one.truth.people.len(), 1);
        let out = det.detect(&one.robot.scan, None).unwrap();
        let truth = one.truth.people[0].in_laser;
        let found = out.in_laser.people.iter().any(|p| p.position.dist(truth) <= 0.30);
        if cfg == PetraConfig::corrected() {
            assert!(found, "person at {truth:?} not found: {:?}", out.in_laser.people);
        } else {
            // The original's pairing stops at the first failing pair (phantom legs at (0, 2.56)
            // m among them), so it may miss the person: reported, not asserted.
            eprintln!(
                "one person, original pipeline: found = {found}, people {:?}, legs {:?}",
                out.in_laser.people, out.in_laser.legs
            );
        }
        let empty = &recs[17].frames[2];
        assert!(empty.truth.people.is_empty());
        let out = det.detect(&empty.robot.scan, None).unwrap();
        // Reported, not asserted: what the published model makes of an empty corridor.
        eprintln!(
            "empty corridor ({:?} threshold): {} people, {} legs",
            cfg.postprocess.threshold,
            out.in_laser.people.len(),
            out.in_laser.legs.len()
        );
    }
}
