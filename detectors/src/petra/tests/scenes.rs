//! Hand-built scenes through post-processing, the detector seam and the geometric baseline.

use super::super::{
    BaselineConfig, GeometricLegDetector, GridMap, LegProbabilityModel, NetworkModel,
    OccupancyConfig, PetraConfig, PetraDetector, PostprocessConfig, Result, ThresholdMode,
    calibrate_absolute_threshold, leg_mask,
};
use super::cast;
use crate::nn::{Network, Nhwc, Param, Trainable};
use scanbench_types::{Point2, Pose2};

/// A model that knows where the legs are: logit +8 on occupied pixels within 0.2 m of a leg.
struct Oracle {
    geo: OccupancyConfig,
    legs: Vec<Point2>,
}

impl LegProbabilityModel for Oracle {
    fn leg_logits(&mut self, input: &GridMap) -> Result<GridMap> {
        let n = input.size_px;
        let mut out = GridMap::from_cells(n, vec![-8.0; n * n])?;
        for r in 0..n {
            for c in 0..n {
                let p = self.geo.pixel_to_point(r as f64, c as f64);
                if input.cells[r * n + c] > 0.0 && self.legs.iter().any(|l| l.dist(p) < 0.2) {
                    out.cells[r * n + c] = 8.0;
                }
            }
        }
        Ok(out)
    }
}

fn two_legs_and_wall() -> (scanbench_types::LaserScan, Vec<Point2>) {
    let legs = vec![Point2::new(2.0, 0.15), Point2::new(2.0, -0.15)];
    (cast(&[(legs[0], 0.06), (legs[1], 0.06)], Some(4.0)), legs)
}

#[test]
fn detector_finds_the_person_in_laser_and_odom_frames() {
    let (scan, legs) = two_legs_and_wall();
    let cfg = PetraConfig::corrected();
    let mut det = PetraDetector::new(cfg, Oracle { geo: cfg.occupancy, legs }).unwrap();
    let pose = Pose2::new(10.0, -1.0, std::f64::consts::FRAC_PI_2);
    let out = det.detect(&scan, Some(&pose)).unwrap();
    assert_eq!(out.in_laser.people.len(), 1);
    let p = out.in_laser.people[0].position;
    assert!(p.dist(Point2::new(1.95, 0.0)) < 0.05, "{p:?}");
    let q = out.in_odom.unwrap().people[0].position;
    // Laser x is odom y: (10 - 0, -1 + 1.95).
    assert!(q.dist(Point2::new(10.0 - p.y, -1.0 + p.x)) < 1e-12);
    let bad = Pose2::new(f64::NAN, 0.0, 0.0);
    assert!(det.detect(&scan, Some(&bad)).is_err());
}

#[test]
fn a_wrong_sized_model_output_is_an_error() {
    struct Tiny;
    impl LegProbabilityModel for Tiny {
        fn leg_logits(&mut self, _: &GridMap) -> Result<GridMap> {
            Ok(GridMap::zeros(8))
        }
    }
    let (scan, _) = two_legs_and_wall();
    let mut det = PetraDetector::new(PetraConfig::corrected(), Tiny).unwrap();
    assert!(det.detect(&scan, None).is_err());
}

/// A one-parameter "network": logits = w · (input − 1/2).
struct Gain(Vec<Param>);

impl Trainable for Gain {
    fn params(&self) -> &[Param] {
        &self.0
    }
    fn params_mut(&mut self) -> &mut [Param] {
        &mut self.0
    }
}

impl Network for Gain {
    fn forward_train(&mut self, _: &Nhwc) -> &Nhwc {
        unreachable!("not trained in this test")
    }
    fn backward(&mut self, _: &Nhwc) {}
    fn forward(&mut self, input: &Nhwc) -> Nhwc {
        let w = self.0[0].value[0];
        let data = input.data.iter().map(|&v| w * (v - 0.5)).collect();
        Nhwc::from_vec(input.n, input.h, input.w, input.c, data)
    }
}

#[test]
fn any_network_plugs_into_the_seam() {
    // Every occupied pixel is a leg: on a scene of two legs alone, one person.
    let scan = cast(&[(Point2::new(2.0, 0.15), 0.06), (Point2::new(2.0, -0.15), 0.06)], None);
    let net = Gain(vec![Param::new("gain", vec![1], vec![20.0])]);
    let mut det = PetraDetector::new(PetraConfig::corrected(), NetworkModel(net)).unwrap();
    let out = det.detect(&scan, None).unwrap();
    assert_eq!(out.in_laser.people.len(), 1);
    assert!(out.in_laser.people[0].position.dist(Point2::new(1.95, 0.0)) < 0.05);
    assert!(out.in_laser.unpaired_legs.is_empty());
}

#[test]
fn per_image_normalisation_lights_the_brightest_pixel_of_an_empty_scene() {
    let mut prob = GridMap::from_cells(4, vec![0.01; 16]).unwrap();
    prob.set(1, 2, 0.02);
    let original = leg_mask(&prob, ThresholdMode::PerImageMinMax { level: 200 }).unwrap();
    assert_eq!(original.iter().filter(|&&m| m).count(), 1);
    let absolute = leg_mask(&prob, ThresholdMode::Absolute { probability: 0.5 }).unwrap();
    assert!(absolute.iter().all(|&m| !m));
    // 200.5 rounds to 200 (ties to even) and is not > 200; 201/255 of the range passes.
    let prob = GridMap::from_cells(2, vec![0.0, 200.5 / 255.0, 201.0 / 255.0, 1.0]).unwrap();
    let m = leg_mask(&prob, ThresholdMode::PerImageMinMax { level: 200 }).unwrap();
    assert_eq!(m, vec![false, false, true, true]);
    let nan = GridMap::from_cells(2, vec![0.0, f32::NAN, 0.0, 0.0]).unwrap();
    assert!(leg_mask(&nan, ThresholdMode::Absolute { probability: 0.5 }).is_err());
}

#[test]
fn calibration_picks_the_threshold_that_separates_the_classes() {
    // Leg pixels at 0.7, background at 0.3 and 0.6: anything in [0.60, 0.70) separates them.
    let prob = GridMap::from_cells(2, vec![0.7, 0.7, 0.3, 0.6]).unwrap();
    let label = GridMap::from_cells(2, vec![1.0, 1.0, 0.0, 0.0]).unwrap();
    let t = calibrate_absolute_threshold(&[(&prob, &label)]).unwrap();
    assert!((t - 0.60).abs() < 1e-6, "{t}");
    let empty = GridMap::zeros(2);
    assert!(calibrate_absolute_threshold(&[(&prob, &empty)]).is_err());
}

#[test]
fn invalid_postprocess_configs_are_rejected() {
    let mut cfg = PostprocessConfig::corrected();
    cfg.threshold = ThresholdMode::Absolute { probability: 1.5 };
    assert!(cfg.validate().is_err());
    let mut cfg = PostprocessConfig::corrected();
    cfg.pairing.min_leg_distance_m = 0.6;
    assert!(cfg.validate().is_err());
}

#[test]
fn baseline_finds_two_legs_and_rejects_the_wall() {
    let (scan, _) = two_legs_and_wall();
    let det = GeometricLegDetector::new(BaselineConfig::default()).unwrap();
    let frame = det.detect(&scan);
    assert_eq!(frame.legs.len(), 2, "{:?}", det.segments(&scan));
    assert_eq!(frame.people.len(), 1);
    let p = frame.people[0].position;
    assert!(p.dist(Point2::new(1.96, 0.0)) < 0.04, "{p:?}");
    for s in det.segments(&scan).iter().filter(|s| s.centroid.x > 3.0) {
        assert!(s.score < 0.5, "wall segment scored {}", s.score);
    }
    let leg = det.segments(&scan).into_iter().find(|s| s.score > 0.5).unwrap();
    assert!((leg.features.circle_radius_m - 0.06).abs() < 0.005);
    assert!(leg.features.circle_rms_m < 1e-3);
}

#[test]
fn baseline_ignores_a_pillar_and_an_empty_corridor() {
    let det = GeometricLegDetector::new(BaselineConfig::default()).unwrap();
    let pillar = cast(&[(Point2::new(1.5, 0.0), 0.30)], Some(4.0));
    assert!(det.detect(&pillar).legs.is_empty());
    let corridor = cast(&[], Some(3.0));
    assert!(det.detect(&corridor).legs.is_empty());
    let bad = BaselineConfig { min_width_m: 0.5, ..BaselineConfig::default() };
    assert!(GeometricLegDetector::new(bad).is_err());
}

#[test]
fn configs_round_trip_through_serde_and_reject_unknown_fields() {
    let orig = PetraConfig::original();
    let json = serde_json::to_string(&orig).unwrap();
    assert_eq!(serde_json::from_str::<PetraConfig>(&json).unwrap(), orig);
    // Missing fields take the corrected defaults.
    let partial = r#"{"postprocess": {"threshold": {"mode": "absolute", "probability": 0.3}}}"#;
    let cfg: PetraConfig = serde_json::from_str(partial).unwrap();
    assert_eq!(cfg.postprocess.threshold, ThresholdMode::Absolute { probability: 0.3 });
    assert_eq!(cfg.occupancy, OccupancyConfig::petra());
    assert!(serde_json::from_str::<PetraConfig>(r#"{"occupancy": {"size": 64}}"#).is_err());
}
