//! The published golden vectors (`../shared/petra_models/`); skipped when absent.

use super::super::{
    GridMap, OccupancyConfig, PostprocessConfig, ThresholdMode, people_from_probabilities,
};
use safetensors::SafeTensors;
use scanbench_types::Point2;

const ONE_PERSON: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/petra_models/golden_one_person.safetensors");
const UNSATURATED: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../shared/petra_models/golden_unsaturated.safetensors"
);

fn read(path: &str) -> Option<Vec<u8>> {
    match std::fs::read(path) {
        Ok(b) => Some(b),
        Err(e) => {
            eprintln!("skipping golden test: cannot read {path}: {e}");
            None
        }
    }
}

fn tensor(st: &SafeTensors<'_>, name: &str) -> Vec<f32> {
    let t = st.tensor(name).unwrap_or_else(|e| panic!("golden tensor {name}: {e}"));
    t.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
}

fn golden_scan(st: &SafeTensors<'_>) -> scanbench_types::LaserScan {
    let mut scan = super::urg_scan(tensor(st, "ranges"));
    scan.angle_min = tensor(st, "angle_min")[0];
    scan.angle_increment = tensor(st, "angle_increment")[0];
    scan
}

#[test]
fn compat_rasteriser_reproduces_the_golden_input_image_exactly() {
    let Some(bytes) = read(ONE_PERSON) else { return };
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let scan = golden_scan(&st);
    let cfg = OccupancyConfig::petra_compatible();
    let input = cfg.model_input(&cfg.rasterise(&scan).unwrap());
    let expected = tensor(&st, "input_image");
    assert_eq!(input.cells.len(), expected.len());
    let diff = input.cells.iter().zip(&expected).filter(|(a, b)| a != b).count();
    assert_eq!(diff, 0, "{diff} pixels differ from the golden input image");
    // The corrected mode differs (no offset): the same scene lands a beam over.
    let corrected = OccupancyConfig::petra().rasterise(&scan).unwrap();
    let moved = corrected.cells.iter().zip(&expected).filter(|(a, b)| (**a > 0.0) != (**b > 0.0));
    assert!(moved.count() > 0);
}

#[test]
fn compat_rasteriser_matches_the_golden_unit_image() {
    let (Some(one), Some(unsat)) = (read(ONE_PERSON), read(UNSATURATED)) else { return };
    let st = SafeTensors::deserialize(&one).unwrap();
    let unit = tensor(&SafeTensors::deserialize(&unsat).unwrap(), "unit_input_image");
    let map = OccupancyConfig::petra_compatible().rasterise(&golden_scan(&st)).unwrap();
    assert_eq!(map.cells, unit);
}

fn golden_probabilities(bytes: &[u8]) -> GridMap {
    let st = SafeTensors::deserialize(bytes).unwrap();
    GridMap::from_cells(256, tensor(&st, "sigmoid_output")).unwrap()
}

#[test]
fn original_postprocessing_of_the_golden_output_finds_the_phantom_and_no_person() {
    let Some(bytes) = read(ONE_PERSON) else { return };
    let prob = golden_probabilities(&bytes);
    let geo = OccupancyConfig::petra_compatible();
    let frame = people_from_probabilities(&prob, &geo, &PostprocessConfig::original()).unwrap();
    // Two leg blobs and two grazing 1-pixel blobs; each 1-pixel contour is a phantom leg at
    // (0, 2.56) m; the closest pair is the two phantoms (0 m apart), which fails, so the
    // original's pairing stops with no person.
    assert_eq!(frame.legs.len(), 4, "{:?}", frame.legs);
    let phantoms =
        frame.legs.iter().filter(|l| l.position.dist(Point2::new(0.0, 2.56)) < 1e-6).count();
    assert_eq!(phantoms, 2);
    let real: Vec<_> = frame.legs.iter().filter(|l| l.position.x > 1.0).collect();
    assert_eq!(real.len(), 2);
    assert!(real[0].position.dist(Point2::new(1.93, 0.15)) < 0.01, "{:?}", real[0]);
    // The right leg's blob is a 6-pixel run in row 97 from column 133 plus pixel (98, 133):
    // its contour polygon is the triangle (133, 97) (134, 97) (133, 98), whose centroid
    // (133 1/3, 97 1/3) is 4 cm off the blob's mass centre.
    let (row, col) = (97.0 + 1.0 / 3.0, 133.0 + 1.0 / 3.0);
    let expected = Point2::new(0.02 * row, -0.02 * (col - 128.0));
    assert!(real[1].position.dist(expected) < 1e-4, "{:?} vs {expected:?}", real[1]);
    assert!(frame.people.is_empty());
}

#[test]
fn corrected_postprocessing_of_the_golden_output_finds_the_person() {
    let Some(bytes) = read(ONE_PERSON) else { return };
    let prob = golden_probabilities(&bytes);
    let geo = OccupancyConfig::petra();
    for threshold in
        [ThresholdMode::Absolute { probability: 0.5 }, ThresholdMode::PerImageMinMax { level: 200 }]
    {
        let cfg = PostprocessConfig { threshold, ..PostprocessConfig::corrected() };
        let frame = people_from_probabilities(&prob, &geo, &cfg).unwrap();
        assert_eq!(frame.people.len(), 1, "{threshold:?}: {:?}", frame.people);
        let p = frame.people[0].position;
        // True centre (2.0, 0); the legs' lit front surfaces are 6 cm nearer.
        assert!(p.dist(Point2::new(2.0, 0.0)) < 0.10, "person at {p:?}");
        assert!(frame.people[0].score > 0.99);
    }
}
