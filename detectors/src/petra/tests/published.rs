//! The published PeTra bootstrapping model (`../shared/petra_models/`) through the detector;
//! skipped when absent.

use super::super::{PetraConfig, PetraDetector};
use super::cast;
use crate::nn::{UNet, UNetConfig};
use scanbench_types::{LaserScan, Point2};

const MODEL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../shared/petra_models/petra_bootstrapping.safetensors"
);

fn model() -> Option<UNet> {
    if !std::path::Path::new(MODEL).exists() {
        eprintln!("skipping: {MODEL} not found");
        return None;
    }
    Some(UNet::load_keras(MODEL, UNetConfig::petra()).expect("published model loads"))
}

/// A 2 m wide corridor (walls at y = ±1 m), closed 4.5 m ahead, seen along its axis.
fn corridor(people: &[Point2]) -> LaserScan {
    let mut discs = Vec::new();
    for p in people {
        discs.push((*p + Point2::new(0.0, 0.15), 0.06));
        discs.push((*p + Point2::new(0.0, -0.15), 0.06));
    }
    let mut scan = cast(&discs, Some(4.5));
    // Side walls: ranges to y = ±1 where nearer than what is already hit.
    for i in 0..scan.ranges.len() {
        let a = scan.beam_angle(i);
        let s = a.sin().abs();
        if s > 1e-9 {
            let r = (1.0 / s) as f32;
            if r < scan.ranges[i] && r <= 5.6 {
                scan.ranges[i] = r;
            }
        }
    }
    scan
}

#[test]
fn published_model_finds_the_person_in_a_corridor() {
    let Some(net) = model() else { return };
    let person = Point2::new(2.0, 0.2);
    let scan = corridor(&[person]);
    for cfg in [PetraConfig::corrected(), PetraConfig::original()] {
        let mut det = PetraDetector::new(cfg, net.clone()).unwrap();
        let out = det.detect(&scan, None).unwrap();
        let near = out.in_laser.people.iter().filter(|p| p.position.dist(person) < 0.30).count();
        eprintln!(
            "corridor, one person, {}: people {:?}, legs {}",
            if cfg == PetraConfig::original() { "original" } else { "corrected" },
            out.in_laser.people.iter().map(|p| (p.position.x, p.position.y)).collect::<Vec<_>>(),
            out.in_laser.legs.len()
        );
        if cfg == PetraConfig::corrected() {
            assert_eq!(near, 1, "corrected pipeline misses the person: {:?}", out.in_laser);
            assert_eq!(out.in_laser.people.len(), 1, "false people: {:?}", out.in_laser.people);
        }
    }
}

#[test]
fn published_model_on_an_empty_corridor() {
    let Some(net) = model() else { return };
    let scan = corridor(&[]);
    let mut det = PetraDetector::new(PetraConfig::corrected(), net.clone()).unwrap();
    let out = det.detect(&scan, None).unwrap();
    let max_p = out.probabilities.cells.iter().copied().fold(0.0f32, f32::max);
    eprintln!(
        "empty corridor, corrected: {} people, {} legs, max leg probability {max_p}",
        out.in_laser.people.len(),
        out.in_laser.legs.len()
    );
    assert!(out.in_laser.people.is_empty(), "{:?}", out.in_laser.people);
    // The original's per-image normalisation lights the brightest pixels whatever they are,
    // unless the sigmoid is flat: on its 0..255 input this model's logits are in the
    // thousands, so an empty scene's sigmoid is exactly 0 everywhere and nothing passes.
    let mut orig = PetraDetector::new(PetraConfig::original(), net).unwrap();
    let o = orig.detect(&scan, None).unwrap();
    let (lo, hi) =
        o.probabilities.cells.iter().fold((1.0f32, 0.0f32), |(l, h), &p| (l.min(p), h.max(p)));
    eprintln!(
        "empty corridor, original: {} people, {} legs, sigmoid in [{lo}, {hi}]",
        o.in_laser.people.len(),
        o.in_laser.legs.len()
    );
    assert_eq!(o.in_laser.legs.is_empty(), lo == hi);
    assert!(o.in_laser.people.is_empty());
}
