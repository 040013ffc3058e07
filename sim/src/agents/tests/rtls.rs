use crate::agents::{AgentError, PersonTruth, Rtls, RtlsConfig, RtlsTag};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use scanbench_types::Point2;

fn truth(id: u32, center: Point2) -> PersonTruth {
    PersonTruth {
        id,
        center,
        velocity: Point2::default(),
        left_leg: center,
        right_leg: center,
        leg_radius_m: 0.06,
    }
}

fn tags() -> Vec<RtlsTag> {
    vec![RtlsTag { tag_id: 20, person: 1 }, RtlsTag { tag_id: 10, person: 0 }]
}

const LO: Point2 = Point2::new(0.0, 0.0);
const HI: Point2 = Point2::new(8.0, 6.0);

#[test]
fn mean_error_over_the_map_is_thirty_centimetres() {
    for seed in [1, 2, 3] {
        let mut rtls = Rtls::new(RtlsConfig::default(), tags(), LO, HI, seed).unwrap();
        let mut rng = StdRng::seed_from_u64(seed + 100);
        let (mut sum, mut n) = (0.0, 0.0);
        for k in 0..6000 {
            let people: Vec<_> = (0..2)
                .map(|id| {
                    truth(id, Point2::new(rng.random_range(0.0..8.0), rng.random_range(0.0..6.0)))
                })
                .collect();
            for r in rtls.poll(k as f64 * 0.1, &people).unwrap() {
                sum += r.position.dist(people[r.person as usize].center);
                n += 1.0;
            }
        }
        let mean = sum / n;
        assert!((mean - 0.30).abs() < 0.03, "seed {seed}: mean error {mean} m");
    }
}

#[test]
fn error_varies_across_the_map() {
    let rtls = Rtls::new(RtlsConfig::default(), tags(), LO, HI, 5).unwrap();
    let mut biases = Vec::new();
    for i in 0..40 {
        for j in 0..30 {
            let p = Point2::new(0.1 + 0.2 * i as f64, 0.1 + 0.2 * j as f64);
            biases.push(rtls.bias_at(p).norm());
        }
    }
    biases.sort_by(f64::total_cmp);
    let (p10, p90) = (biases[biases.len() / 10], biases[biases.len() * 9 / 10]);
    assert!(p90 > 3.0 * p10, "bias 10th percentile {p10} m, 90th {p90} m");
    // Neighbouring points 5 cm apart have nearly the same bias (smooth field).
    let a = rtls.bias_at(Point2::new(4.0, 3.0));
    let b = rtls.bias_at(Point2::new(4.05, 3.0));
    assert!(a.dist(b) < 0.1 * biases[biases.len() - 1]);
}

#[test]
fn ten_hertz_per_tag_in_tag_order() {
    let mut rtls = Rtls::new(RtlsConfig::default(), tags(), LO, HI, 1).unwrap();
    let people = [truth(0, Point2::new(1.0, 1.0)), truth(1, Point2::new(3.0, 2.0))];
    let mut readings = rtls.poll(0.95, &people).unwrap();
    readings.extend(rtls.poll(1.0, &people).unwrap());
    assert_eq!(readings.len(), 2 * 11); // stamps 0.0, 0.1, ..., 1.0
    assert_eq!((readings[0].tag_id, readings[0].person), (10, 0));
    assert_eq!((readings[1].tag_id, readings[1].person), (20, 1));
    assert!((readings[21].stamp_s - 1.0).abs() < 1e-12);
    // A person who left the scene gives no readings.
    assert_eq!(rtls.poll(1.1, &people[..1]).unwrap().len(), 1);
    assert!(rtls.poll(f64::NAN, &people).is_err());
}

#[test]
fn more_tags_than_the_system_has_is_an_error() {
    let three = vec![
        RtlsTag { tag_id: 0, person: 0 },
        RtlsTag { tag_id: 1, person: 1 },
        RtlsTag { tag_id: 2, person: 2 },
    ];
    assert_eq!(
        Rtls::new(RtlsConfig::default(), three, LO, HI, 0).unwrap_err(),
        AgentError::TooManyTags { count: 3, max: 2 }
    );
    let dup = vec![RtlsTag { tag_id: 4, person: 0 }, RtlsTag { tag_id: 4, person: 1 }];
    assert!(Rtls::new(RtlsConfig::default(), dup, LO, HI, 0).is_err());
    assert!(Rtls::new(RtlsConfig::default(), tags(), HI, LO, 0).is_err());
    let rtls = Rtls::new(RtlsConfig::default(), tags(), LO, HI, 0).unwrap();
    assert!(rtls.check_people(&[0, 1]).is_ok());
    assert!(matches!(
        rtls.check_people(&[0]),
        Err(AgentError::UnknownPerson { tag_id: 20, person: 1 })
    ));
}

#[test]
fn same_seed_same_readings() {
    let run = || {
        let mut rtls = Rtls::new(RtlsConfig::default(), tags(), LO, HI, 9).unwrap();
        let people = [truth(0, Point2::new(1.0, 1.0)), truth(1, Point2::new(3.0, 2.0))];
        rtls.poll(2.0, &people).unwrap().iter().map(|r| r.position.x.to_bits()).collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}
