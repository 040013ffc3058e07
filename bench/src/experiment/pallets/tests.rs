use super::data::frame_truth;
use super::*;
use scanbench_detectors::pallet::{ImageConfig, PxBox, rotate_px};
use scanbench_sim::record::Simulator;
use scanbench_sim::scenario::recipe::{Overrides, Recipe};
use scanbench_types::{HitKind, Point2};

/// The first frame of `pallet_tracks` path 0 (one pallet 5 m ahead, long side across the
/// truck's path), with the pallet turned by `extra_yaw` about its centre.
fn first_frame(extra_yaw: f64) -> scanbench_sim::record::Frame {
    let recipe = Recipe::builtin("pallet_tracks").unwrap();
    let overrides = Overrides { recordings: None, frames_per_recording: None };
    let mut s = recipe.scenario(0, 0, overrides).unwrap();
    s.pallets[0].pose_in_world.yaw_rad += extra_yaw;
    let mut sim = Simulator::new(&s).unwrap();
    sim.next_frame().unwrap().unwrap()
}

fn pallet_pixels(frame: &scanbench_sim::record::Frame, img: &ImageConfig) -> Vec<(usize, usize)> {
    frame
        .truth
        .scan
        .beams
        .iter()
        .enumerate()
        .filter(|(_, b)| matches!(b.hit, HitKind::Pallet { .. }))
        .filter_map(|(i, b)| {
            let a = frame.robot.scan.beam_angle(i);
            img.pixel_of(Point2::new(
                f64::from(b.range_m) * a.cos(),
                f64::from(b.range_m) * a.sin(),
            ))
        })
        .collect()
}

/// Seen square-on, the truth box spans the face the scanner sees: 800 mm (33 px at 2.4 cm)
/// or 1200 mm (50 px), plus the 2-pixel padding each side; its depth is at most the other
/// side (through the slots between blocks the plane reaches inner and back blocks).
#[test]
fn truth_box_matches_the_face_geometry() {
    let img = ImageConfig::thesis();
    let px = img.lateral_m / img.size_px as f64;
    for (yaw, face_m) in [(0.0, 1.2), (std::f64::consts::FRAC_PI_2, 0.8)] {
        let frame = first_frame(yaw);
        let truth = frame_truth(&frame, &img);
        assert_eq!(truth.len(), 1);
        let b = truth[0].bbox.expect("pallet visible");
        let expected = face_m / px + 2.0 * data::TRUTH_PAD_PX;
        assert!(
            (b.width() - expected).abs() <= 3.0,
            "face {face_m}: width {} vs {expected}",
            b.width()
        );
        let depth_m = 2.0 - face_m;
        let row_m = img.forward_m / img.size_px as f64;
        assert!(b.height() <= depth_m / row_m + 2.0 * data::TRUTH_PAD_PX + 1.0, "{b:?}");
        assert!(b.height() >= 0.1 / row_m, "{b:?}");
        // Its centre is where the pallet is: about 5 m minus half the depth ahead.
        let (cx, cy) = b.center();
        let c = img.to_laser(cx, cy);
        assert!(c.y.abs() < 0.5 && (3.5..5.0).contains(&c.x), "{c:?}");
    }
}

/// Rotating image and box by ±90° keeps every return of the pallet inside its box.
#[test]
fn augmentation_keeps_boxes_on_the_pallet() {
    let img = ImageConfig::thesis();
    let frame = first_frame(0.3);
    let truth = frame_truth(&frame, &img);
    let b = truth[0].bbox.unwrap();
    let cells = pallet_pixels(&frame, &img);
    assert!(cells.len() >= 10);
    for q in [0, 1, 3] {
        let rb: PxBox = b.rotated(img.size_px, q);
        for &(c, r) in &cells {
            let (rc, rr) = rotate_px(img.size_px, c, r, q);
            assert!(
                rb.contains(rc as f64 + 0.5, rr as f64 + 0.5),
                "q {q}: ({c}, {r}) outside {rb:?}"
            );
        }
    }
}

fn micro() -> PresetConfig {
    let mut cfg = PresetConfig::of(Preset::Ci);
    cfg.scans.recordings = Some(24);
    cfg.tracks = preset::SetSize { recordings: Some(2), frames: None };
    cfg.patch_net = preset::PatchNet { filters: 4, hidden: 8 };
    cfg.schedule.detector_epochs = 1;
    cfg.classifier.canvas = 32;
    cfg.classifier.kernel = 3;
    cfg.classifier.filters = 2;
    cfg.classifier.epochs = 1;
    cfg.classifier.folds = vec![3];
    cfg
}

/// A micro run writes the whole report, and a second run repeats it byte for byte.
#[test]
fn micro_run_writes_a_report_and_repeats() {
    let base = std::env::temp_dir().join(format!("scanbench-pallets-{}", std::process::id()));
    let run_into = |dir: &str| {
        let out = base.join(dir);
        let opts = Options { preset: micro(), seed: 3, out: out.clone(), progress: false };
        (run(&opts).unwrap(), out)
    };
    let (a, out_a) = run_into("a");
    let (b, out_b) = run_into("b");
    assert_eq!(a.headline, b.headline);
    for f in
        ["report.md", "kfold.csv", "tracking_paths.csv", "tracking_pallets.csv", "training.csv"]
    {
        let (x, y) = (std::fs::read(out_a.join(f)).unwrap(), std::fs::read(out_b.join(f)).unwrap());
        assert!(!x.is_empty() && x == y, "{f} differs between runs");
    }
    let report = std::fs::read_to_string(out_a.join("report.md")).unwrap();
    assert!(
        report.contains("## Classifier k-fold") && report.contains("tracks_pallet_tracks_0000.png")
    );
    assert!(out_a.join("tracks_pallet_tracks_0001.png").exists());
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn bad_configurations_are_errors() {
    let mut cfg = micro();
    cfg.schedule.test_fraction = 1.0;
    let opts =
        Options { preset: cfg, seed: 0, out: std::env::temp_dir().join("never"), progress: false };
    assert!(run(&opts).unwrap_err().to_string().contains("test_fraction"));
    let mut cfg = micro();
    cfg.classifier.canvas = 4;
    assert!(cfg.validate().unwrap_err().to_string().contains("canvas"));
}
