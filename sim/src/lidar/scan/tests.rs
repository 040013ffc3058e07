use super::*;
use crate::cast::rapier::RapierCaster;
use crate::lidar::{DropoutConfig, MixedPixelConfig, NoiseConfig, RangeSigma};
use crate::scene::Scene;
use crate::world::World;
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, StandardNormal};

/// Returns the same hit for every beam, or a step edge: beams below `split` at `near_m`, the
/// rest at `far_m`.
struct StepCaster {
    near_m: f64,
    far_m: f64,
    split: usize,
    material: u16,
    incidence_cos: f32,
}

impl Caster for StepCaster {
    fn cast_scan(&mut self, _: Pose2, beams: &BeamTable, max_range_m: f64, out: &mut Vec<CastHit>) {
        out.clear();
        out.extend((0..beams.len()).map(|i| {
            let r = if i < self.split { self.near_m } else { self.far_m };
            if r > max_range_m {
                CastHit::NONE
            } else {
                CastHit {
                    range_m: r,
                    label: HitKind::Wall,
                    material: self.material,
                    incidence_cos: self.incidence_cos,
                }
            }
        }));
    }
}

fn flat(r: f64) -> StepCaster {
    StepCaster { near_m: r, far_m: r, split: 0, material: 0, incidence_cos: 1.0 }
}

fn only(noise: NoiseConfig) -> Lidar {
    let mut cfg = LidarConfig::urg_04lx();
    cfg.noise = noise;
    Lidar::new(cfg).unwrap()
}

fn rng() -> StdRng {
    StdRng::seed_from_u64(42)
}

#[test]
fn header_fields_follow_the_config() {
    let lidar = Lidar::new(LidarConfig::urg_04lx()).unwrap();
    let (scan, truth) = lidar.scan(&mut flat(2.0), Pose2::IDENTITY, 3.5, &mut rng());
    assert_eq!(scan.stamp_s, 3.5);
    assert_eq!(scan.frame_id, "laser");
    assert_eq!(scan.ranges.len(), 682);
    assert_eq!(truth.beams.len(), 682);
    assert!(scan.intensities.is_empty());
    assert_eq!(scan.angle_min, (-340.0 * std::f64::consts::TAU / 1024.0) as f32);
    assert_eq!(scan.angle_max, (341.0 * std::f64::consts::TAU / 1024.0) as f32);
    assert_eq!(scan.scan_time, 0.1);
    // 1024 steps per revolution at 10 Hz.
    assert_eq!(scan.time_increment, (0.1 / 1024.0) as f32);
    assert_eq!((scan.range_min, scan.range_max), (0.02, 5.6));
    let utm = Lidar::new(LidarConfig::utm_30lx()).unwrap();
    let (scan, _) = utm.scan(&mut flat(2.0), Pose2::IDENTITY, 0.0, &mut rng());
    assert_eq!(scan.intensities.len(), 1081);
}

#[test]
fn noise_off_gives_exact_ranges_and_rep117_specials() {
    let lidar = only(NoiseConfig::off());
    let (scan, truth) = lidar.scan(&mut flat(2.345678), Pose2::IDENTITY, 0.0, &mut rng());
    assert!(scan.ranges.iter().all(|&r| r == 2.345678f32));
    assert!(truth.beams.iter().all(|b| b.range_m == 2.345678f32 && b.hit == HitKind::Wall));
    // Closer than range_min reads -inf, but the truth keeps the exact range.
    let (scan, truth) = lidar.scan(&mut flat(0.01), Pose2::IDENTITY, 0.0, &mut rng());
    assert!(scan.ranges.iter().all(|&r| r == f32::NEG_INFINITY));
    assert!(truth.beams.iter().all(|b| b.range_m == 0.01f32));
    // Beyond range_max: +inf and "nothing".
    let (scan, truth) = lidar.scan(&mut flat(7.0), Pose2::IDENTITY, 0.0, &mut rng());
    assert!(scan.ranges.iter().all(|&r| r == f32::INFINITY));
    assert!(truth.beams.iter().all(|b| b.range_m == f32::INFINITY && b.hit == HitKind::Nothing));
    // A non-finite pose: invalid readings.
    let (scan, truth) = lidar.scan(&mut flat(2.0), Pose2::new(f64::NAN, 0.0, 0.0), 0.0, &mut rng());
    assert!(scan.ranges.iter().all(|r| r.is_nan()));
    assert!(truth.beams.iter().all(|b| b.hit == HitKind::Nothing));
}

/// Sample standard deviation of `r - mean`.
fn sigma(v: &[f32], truth: f64) -> f64 {
    let n = v.len() as f64;
    (v.iter().map(|&r| (r as f64 - truth).powi(2)).sum::<f64>() / n).sqrt()
}

#[test]
fn gaussian_sigma_follows_the_urg_datasheet_reading() {
    let noise = NoiseConfig {
        range_sigma: LidarConfig::urg_04lx().noise.range_sigma,
        ..NoiseConfig::off()
    };
    let lidar = only(noise);
    let mut r = rng();
    let mut near = Vec::new();
    let mut far = Vec::new();
    for _ in 0..30 {
        near.extend(lidar.scan(&mut flat(0.5), Pose2::IDENTITY, 0.0, &mut r).0.ranges);
        far.extend(lidar.scan(&mut flat(4.0), Pose2::IDENTITY, 0.0, &mut r).0.ranges);
    }
    // σ = 10 mm to 1 m, 1 % (40 mm) at 4 m; 20,460 samples give σ within ~1 %.
    let (s_near, s_far) = (sigma(&near, 0.5), sigma(&far, 4.0));
    assert!((s_near - 0.010).abs() < 0.0005, "{s_near}");
    assert!((s_far - 0.040).abs() < 0.002, "{s_far}");
    let mean = far.iter().map(|&r| r as f64).sum::<f64>() / far.len() as f64;
    assert!((mean - 4.0).abs() < 0.002, "{mean}");
}

#[test]
fn quantisation_gives_whole_centimetres_for_the_s3000() {
    let mut cfg = LidarConfig::s3000();
    cfg.noise = NoiseConfig { quantise: true, ..NoiseConfig::off() };
    let lidar = Lidar::new(cfg).unwrap();
    let (scan, _) = lidar.scan(&mut flat(3.45678), Pose2::IDENTITY, 0.0, &mut rng());
    assert!(scan.ranges.iter().all(|&r| r == 3.46f32));
    let noisy = Lidar::new(LidarConfig::s3000()).unwrap();
    let (scan, _) = noisy.scan(&mut flat(3.45678), Pose2::IDENTITY, 0.0, &mut rng());
    for &r in scan.ranges.iter().filter(|r| r.is_finite()) {
        let cm = r as f64 * 100.0;
        assert!((cm - cm.round()).abs() < 1e-3, "{r}");
    }
}

#[test]
fn dropouts_follow_material_and_incidence() {
    let mut lidar = only(NoiseConfig {
        dropout: Some(DropoutConfig { scale: 1.0, dark_range_gain: 0.0, nan_fraction: 0.0 }),
        ..NoiseConfig::off()
    });
    let mut m = Material::neutral("m");
    m.dropout_base = 0.0;
    m.dropout_grazing = 1.0;
    m.dropout_grazing_exponent = 1.0;
    lidar = lidar.with_materials(&[m]);
    // Head-on: never lost. Grazing (cos 0): always lost. cos 0.5: half.
    let mut c = flat(2.0);
    let (scan, _) = lidar.scan(&mut c, Pose2::IDENTITY, 0.0, &mut rng());
    assert!(scan.ranges.iter().all(|&r| r == 2.0));
    c.incidence_cos = 0.0;
    let (scan, truth) = lidar.scan(&mut c, Pose2::IDENTITY, 0.0, &mut rng());
    assert!(scan.ranges.iter().all(|&r| r == f32::INFINITY));
    assert!(truth.beams.iter().all(|b| b.range_m == 2.0), "truth is noise-free");
    c.incidence_cos = 0.5;
    let (scan, _) = lidar.scan(&mut c, Pose2::IDENTITY, 0.0, &mut rng());
    let lost = scan.ranges.iter().filter(|r| r.is_infinite()).count();
    assert!((lost as f64 / 682.0 - 0.5).abs() < 0.07, "{lost}");
    // Lost returns as NaN.
    let mut cfg = lidar.config().clone();
    cfg.noise.dropout = Some(DropoutConfig { scale: 1.0, dark_range_gain: 0.0, nan_fraction: 1.0 });
    let nan = Lidar::new(cfg)
        .unwrap()
        .with_materials(&[Material { dropout_base: 1.0, ..Material::neutral("x") }]);
    let (scan, _) = nan.scan(&mut c, Pose2::IDENTITY, 0.0, &mut rng());
    assert!(scan.ranges.iter().all(|r| r.is_nan()));
}

#[test]
fn mixed_pixels_fall_between_fore_and_background() {
    let lidar = only(NoiseConfig {
        mixed_pixel: Some(MixedPixelConfig { probability: 1.0, min_jump_m: 0.5 }),
        ..NoiseConfig::off()
    });
    let mut c = StepCaster { near_m: 1.0, far_m: 3.0, split: 300, material: 0, incidence_cos: 1.0 };
    let (scan, truth) = lidar.scan(&mut c, Pose2::IDENTITY, 0.0, &mut rng());
    for (i, &r) in scan.ranges.iter().enumerate() {
        if i == 299 || i == 300 {
            assert!(r > 1.0 && r < 3.0, "beam {i}: {r}");
        } else {
            assert_eq!(r, truth.beams[i].range_m, "beam {i}");
        }
    }
    // Below the jump threshold nothing mixes.
    c.far_m = 1.4;
    let (scan, _) = lidar.scan(&mut c, Pose2::IDENTITY, 0.0, &mut rng());
    assert!(scan.ranges[299] == 1.0 && scan.ranges[300] == 1.4);
}

fn bits(scan: &LaserScan, truth: &ScanTruth) -> Vec<u32> {
    scan.ranges
        .iter()
        .map(|r| r.to_bits())
        .chain(truth.beams.iter().map(|b| b.range_m.to_bits()))
        .collect()
}

/// Scans of the apartment from a few poses with the full noise model, one seed per pose.
fn apartment_scans() -> Vec<Vec<u32>> {
    let scene = Scene::builtin("leon_home_apartment").unwrap();
    let mut world = World::new(&scene).unwrap();
    let lidar = Lidar::new(LidarConfig::urg_04lx()).unwrap().with_materials(world.materials());
    world.sync();
    let world_ref = &world;
    let poses: Vec<Pose2> =
        (0..8).map(|k| Pose2::new(2.0 + 0.3 * k as f64, 1.5, 0.4 * k as f64)).collect();
    use rayon::prelude::*;
    poses
        .par_iter()
        .enumerate()
        .map(|(k, &pose)| {
            let mut caster = RapierCaster::try_from_synced(world_ref, 0.2).unwrap();
            let mut rng = StdRng::seed_from_u64(1000 + k as u64);
            let (scan, truth) = lidar.scan(&mut caster, pose, 0.1 * k as f64, &mut rng);
            bits(&scan, &truth)
        })
        .collect()
}

#[test]
fn scans_are_bit_identical_across_runs_and_thread_counts() {
    let one =
        rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(apartment_scans);
    let two =
        rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(apartment_scans);
    let again = apartment_scans();
    assert_eq!(one, two);
    assert_eq!(one, again);
    // And the noise really is on: a different seed changes the ranges.
    let scene = Scene::builtin("leon_home_apartment").unwrap();
    let mut world = World::new(&scene).unwrap();
    let lidar = Lidar::new(LidarConfig::urg_04lx()).unwrap().with_materials(world.materials());
    let mut caster = RapierCaster::new(&mut world, 0.2);
    let pose = Pose2::new(2.0, 1.5, 0.0);
    let (a, ta) = lidar.scan(&mut caster, pose, 0.0, &mut StdRng::seed_from_u64(1000));
    let (b, tb) = lidar.scan(&mut caster, pose, 0.0, &mut StdRng::seed_from_u64(1001));
    assert_eq!(bits(&a, &ta), one[0]);
    assert_ne!(bits(&a, &ta), bits(&b, &tb));
    assert_eq!(ta, tb, "truth does not depend on the seed");
}

#[test]
fn scan_into_reuses_buffers_and_matches_scan() {
    let lidar = Lidar::new(LidarConfig::urg_04lx()).unwrap();
    let mut buf = ScanBuffers::default();
    let mut c = StepCaster { near_m: 1.0, far_m: 3.0, split: 200, material: 0, incidence_cos: 0.8 };
    lidar.scan_into(&mut c, Pose2::IDENTITY, 1.0, &mut rng(), &mut buf);
    lidar.scan_into(&mut c, Pose2::IDENTITY, 2.0, &mut rng(), &mut buf);
    let (scan, truth) = lidar.scan(&mut c, Pose2::IDENTITY, 2.0, &mut rng());
    assert_eq!(bits(buf.scan.as_ref().unwrap(), &buf.truth), bits(&scan, &truth));
    assert_eq!(buf.scan.unwrap().stamp_s, 2.0);
    let _ = RangeSigma {
        near_sigma_m: 0.0,
        near_limit_m: 0.0,
        far_sigma_m: 0.0,
        far_sigma_fraction: 0.0,
    };
}

#[test]
fn truth_is_the_exact_hits_with_any_noise_and_buffers_of_any_size() {
    // A caster that writes a finite range on its "nothing" beams: truth reads +inf there.
    struct Odd;
    impl Caster for Odd {
        fn cast_scan(&mut self, _: Pose2, beams: &BeamTable, _: f64, out: &mut Vec<CastHit>) {
            out.clear();
            out.extend((0..beams.len()).map(|i| CastHit {
                range_m: 0.5 + 0.01 * i as f64,
                label: if i % 5 == 0 { HitKind::Nothing } else { HitKind::LeftLeg { person: 3 } },
                material: 0,
                incidence_cos: 0.9,
            }));
        }
    }
    let full = LidarConfig::urg_04lx();
    let mut buf = ScanBuffers::default();
    for (k, cfg) in [
        full.clone(),
        LidarConfig { noise: NoiseConfig::off(), ..full.clone() },
        LidarConfig { noise: NoiseConfig { dropout: None, ..full.noise }, ..full.clone() },
        LidarConfig::s3000(),
        full,
    ]
    .into_iter()
    .enumerate()
    {
        let lidar = Lidar::new(cfg).unwrap();
        lidar.scan_into(&mut Odd, Pose2::IDENTITY, 0.0, &mut rng(), &mut buf);
        let beams = &buf.truth.beams;
        assert_eq!(beams.len(), lidar.config().beams, "config {k}");
        for (i, t) in beams.iter().enumerate() {
            if i % 5 == 0 {
                assert_eq!((t.range_m, t.hit), (f32::INFINITY, HitKind::Nothing), "{k}: {i}");
            } else {
                let want = (0.5 + 0.01 * i as f64) as f32;
                assert_eq!((t.range_m, t.hit), (want, HitKind::LeftLeg { person: 3 }), "{k}: {i}");
            }
        }
    }
    // A non-finite pose: no cast, every beam "nothing".
    let lidar = Lidar::new(LidarConfig::urg_04lx()).unwrap();
    lidar.scan_into(&mut Odd, Pose2::new(f64::NAN, 0.0, 0.0), 0.0, &mut rng(), &mut buf);
    assert!(buf.truth.beams.iter().all(|t| t.hit == HitKind::Nothing && t.range_m.is_infinite()));
}

#[test]
fn noise_scratch_carries_nothing_between_scans() {
    // One scratch through sensors with different terms on and different beam counts, each
    // result compared with a fresh scratch's for the same rng state.
    let step =
        |split| StepCaster { near_m: 1.2, far_m: 3.0, split, material: 1, incidence_cos: 0.4 };
    let full = LidarConfig::urg_04lx();
    let variants = [
        full.clone(),
        LidarConfig { noise: NoiseConfig { mixed_pixel: None, ..full.noise }, ..full.clone() },
        LidarConfig::s3000(),
        LidarConfig { noise: NoiseConfig::off(), ..full.clone() },
        full,
    ];
    let mut scratch = NoiseScratch::default();
    for (k, cfg) in variants.into_iter().enumerate() {
        let lidar = Lidar::new(cfg).unwrap();
        let mut hits = Vec::new();
        step(100 + 40 * k).cast_scan(Pose2::IDENTITY, lidar.beam_table(), 30.0, &mut hits);
        let (mut reused, mut fresh) = ((Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
        let seed = 40 + k as u64;
        let mut r = StdRng::seed_from_u64(seed);
        lidar.measure_with(&hits, &mut r, &mut scratch, &mut reused.0, &mut reused.1);
        lidar.measure(&hits, &mut StdRng::seed_from_u64(seed), &mut fresh.0, &mut fresh.1);
        let b = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(b(&reused.0), b(&fresh.0), "variant {k}: ranges");
        assert_eq!(b(&reused.1), b(&fresh.1), "variant {k}: intensities");
        assert_eq!(reused.0.len(), hits.len());
    }
}

#[test]
fn inlined_integer_power_has_the_bits_of_powi() {
    for k in 0..=16 {
        for i in 0..=200 {
            let x = f64::from(i) / 200.0;
            let want = x.powi(k).to_bits();
            assert_eq!(powi_unrolled::<5>(x, k as u64).to_bits(), want, "{x}^{k}");
            // Fewer squarings suffice below 2^steps.
            let steps = u32::BITS - (k as u32).leading_zeros();
            let fewer = match steps {
                0 => powi_unrolled::<0>(x, k as u64),
                1 => powi_unrolled::<1>(x, k as u64),
                2 => powi_unrolled::<2>(x, k as u64),
                3 => powi_unrolled::<3>(x, k as u64),
                4 => powi_unrolled::<4>(x, k as u64),
                _ => powi_unrolled::<5>(x, k as u64),
            };
            assert_eq!(fewer.to_bits(), want, "{x}^{k} in {steps} steps");
        }
    }
}

/// The noise model one beam at a time, written from the module docs of [`super::noise`] with no
/// passes: what [`Lidar::measure_with`] must reproduce bit for bit.
fn measure_one_beam_at_a_time<R: rand::Rng>(
    lidar: &Lidar,
    hits: &[CastHit],
    rng: &mut R,
) -> (Vec<f32>, Vec<f32>) {
    let c = &lidar.cfg;
    let noise = &c.noise;
    let mut nr = NoiseRng::from_seed(if noise.is_random() { rng.next_u64() } else { 0 });
    let exact: Vec<f64> = hits
        .iter()
        .map(|h| if h.label == HitKind::Nothing { f64::INFINITY } else { h.range_m })
        .collect();
    let (mut ranges, mut intensities) = (Vec::new(), Vec::new());
    for (i, h) in hits.iter().enumerate() {
        let resp = lidar.response(h.material);
        let mut r = exact[i];
        let mut value = f64::INFINITY;
        if r.is_finite() {
            if let Some(mp) = &noise.mixed_pixel {
                let jump = |j: Option<usize>| match j.map(|j| exact[j]) {
                    Some(o) if o.is_finite() => ((o - r).abs(), o),
                    _ => (0.0, f64::NAN),
                };
                let (left, right) =
                    (jump(i.checked_sub(1)), jump(Some(i + 1).filter(|&j| j < hits.len())));
                let (j, o) = if left.0 >= right.0 { left } else { right };
                if j > mp.min_jump_m && nr.uniform() < mp.probability {
                    r += nr.uniform() * (o - r);
                }
            }
            value = r;
            if let Some(d) = &noise.dropout {
                let p = d.scale * resp.dropout(h.incidence_cos as f64)
                    + d.dark_range_gain
                        * (1.0 - resp.reflectivity)
                        * r
                        * r
                        * (1.0 / (c.range_max_m * c.range_max_m));
                if nr.uniform() < p {
                    let nan = d.nan_fraction > 0.0 && nr.uniform() < d.nan_fraction;
                    value = if nan { f64::NAN } else { f64::INFINITY };
                }
            }
            if value.is_finite()
                && let Some(s) = &noise.range_sigma
            {
                let z: f64 = StandardNormal.sample(&mut nr);
                value += s.sigma_m(r) * z;
            }
        }
        if noise.quantise && c.quantisation_m > 0.0 {
            value = round_to_integer(value * (1.0 / c.quantisation_m)) * c.quantisation_m;
        }
        if value < c.range_min_m {
            value = f64::NEG_INFINITY;
        }
        if value > c.range_max_m {
            value = f64::INFINITY;
        }
        ranges.push(value as f32);
        if c.intensities {
            let v = if value.is_finite() {
                1000.0 * resp.reflectivity * h.incidence_cos as f64 / (r * r).max(0.25)
            } else {
                0.0
            };
            intensities.push(v as f32);
        }
    }
    (ranges, intensities)
}

#[test]
fn passes_reproduce_the_one_beam_at_a_time_model_bit_for_bit() {
    use rand::RngExt;
    let apartment: Vec<Material> = Scene::builtin("leon_home_apartment").unwrap().materials;
    let extra = |name: &str, exponent: f64| {
        let mut m = Material::neutral(name);
        (m.dropout_grazing_exponent, m.dropout_grazing) = (exponent, 0.9);
        [apartment.clone(), vec![m]].concat()
    };
    // Integer exponents up to 4 (the power in three squarings) and up to 16 (in five), and one
    // exponent that is not an integer (the `powf` path): (materials, squarings or None).
    let material_sets =
        [(apartment.clone(), Some(3)), (extra("steep", 16.0), Some(5)), (extra("odd", 2.5), None)];
    let mut cfgs = vec![LidarConfig::urg_04lx(), LidarConfig::s3000(), LidarConfig::utm_30lx()];
    let base = LidarConfig::urg_04lx();
    let (full, off) = (base.noise, NoiseConfig::off());
    for noise in [
        off,
        NoiseConfig { mixed_pixel: full.mixed_pixel, ..off },
        NoiseConfig { dropout: full.dropout, ..off },
        NoiseConfig { range_sigma: full.range_sigma, ..off },
        NoiseConfig { quantise: true, ..off },
        NoiseConfig {
            dropout: Some(DropoutConfig { scale: 3.0, dark_range_gain: 0.5, nan_fraction: 0.4 }),
            mixed_pixel: Some(MixedPixelConfig { probability: 0.9, min_jump_m: 0.05 }),
            ..full
        },
    ] {
        cfgs.push(LidarConfig { noise, ..base.clone() });
    }
    let mut scratch = NoiseScratch::default();
    let mut g = StdRng::seed_from_u64(11);
    let runs = material_sets.iter().enumerate();
    for ((set, (materials, squarings)), (k, cfg)) in
        runs.flat_map(|set| cfgs.iter().enumerate().map(move |c| (set, c)))
    {
        let lidar = Lidar::new(cfg.clone()).unwrap().with_materials(materials);
        assert_eq!(lidar.integer_exponents, squarings.is_some());
        if let Some(steps) = squarings {
            assert_eq!(lidar.exponent_steps, *steps);
        }
        for scan in 0..20 {
            // Runs of similar ranges with jumps, gaps with no return, materials beyond the table.
            let n = lidar.config().beams;
            let mut r = 2.0;
            let hits: Vec<CastHit> = (0..n)
                .map(|_| {
                    if g.random_bool(0.05) {
                        r = g.random_range(0.01..40.0);
                    }
                    r = (r + g.random_range(-0.02..0.02f64)).max(0.001);
                    if g.random_bool(0.08) {
                        return CastHit::NONE;
                    }
                    CastHit {
                        range_m: r,
                        label: HitKind::Wall,
                        material: g.random_range(0..materials.len() as u16 + 2),
                        incidence_cos: g.random_range(-0.1..1.1f32),
                    }
                })
                .collect();
            let seed = 1000 * k as u64 + 100 * set as u64 + scan;
            let (want_r, want_i) =
                measure_one_beam_at_a_time(&lidar, &hits, &mut StdRng::seed_from_u64(seed));
            let (mut got_r, mut got_i) = (Vec::new(), Vec::new());
            let mut rng = StdRng::seed_from_u64(seed);
            lidar.measure_with(&hits, &mut rng, &mut scratch, &mut got_r, &mut got_i);
            let b = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(b(&got_r), b(&want_r), "materials {set}, config {k}, scan {scan}: ranges");
            assert_eq!(b(&got_i), b(&want_i), "materials {set}, config {k}, scan {scan}");
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[test]
fn avx2_passes_give_the_generic_passes_bits_on_any_input() {
    use rand::RngExt;
    if !std::arch::is_x86_feature_detected!("avx2") {
        return;
    }
    // Exponents 0 to 16 (every number of squarings), and edge values of the inputs: NaN,
    // signed zeros, infinities and values outside [0, 1] for the incidence; no return, NaN and
    // zero ranges; materials beyond the table.
    let mut g = StdRng::seed_from_u64(5);
    let specials_cos = [f32::NAN, 0.0, -0.0, 1.0, -1.0, 2.0, f32::INFINITY, f32::NEG_INFINITY];
    let specials_r = [f64::NAN, 0.0, -0.0, f64::INFINITY, 1e-300, 1e300];
    for largest in 0..=16u32 {
        let mut materials: Vec<Material> = (0..4)
            .map(|k| {
                let mut m = Material::neutral("m");
                m.dropout_grazing_exponent = f64::from(g.random_range(0..=largest));
                m.dropout_base = [0.0, 0.01, 0.5, 1.0][k];
                m.dropout_grazing = g.random_range(0.0..1.5);
                m.reflectivity = g.random_range(0.0..1.0);
                m
            })
            .collect();
        materials[0].dropout_grazing_exponent = f64::from(largest);
        for (k, noise) in [
            LidarConfig::urg_04lx().noise,
            NoiseConfig { range_sigma: None, mixed_pixel: None, ..LidarConfig::s3000().noise },
            LidarConfig::utm_30lx().noise,
        ]
        .into_iter()
        .enumerate()
        {
            let cfg = LidarConfig { noise, ..LidarConfig::urg_04lx() };
            let lidar = Lidar::new(cfg).unwrap().with_materials(&materials);
            assert!(lidar.integer_exponents);
            for n in (0..12).chain([681, 682]) {
                let hits: Vec<CastHit> = (0..n)
                    .map(|_| CastHit {
                        range_m: if g.random_bool(0.2) {
                            specials_r[g.random_range(0..specials_r.len())]
                        } else {
                            g.random_range(0.0..40.0)
                        },
                        label: [HitKind::Nothing, HitKind::Wall, HitKind::LeftLeg { person: 3 }]
                            [g.random_range(0..3)],
                        material: g.random_range(0..7),
                        incidence_cos: if g.random_bool(0.3) {
                            specials_cos[g.random_range(0..specials_cos.len())]
                        } else {
                            g.random_range(0.0..1.0)
                        },
                    })
                    .collect();
                let run = |fused: bool| {
                    let mut s = NoiseScratch::default();
                    let NoiseScratch { range, other, p_surface, p_drop, dark, sigma, .. } = &mut s;
                    for v in [range, other, p_surface, p_drop, dark, sigma] {
                        v.resize(n, 0.0);
                    }
                    let mut truth = vec![BeamTruth { range_m: 0.0, hit: HitKind::Wall }; n];
                    if fused {
                        // SAFETY: the CPU supports AVX2, checked above.
                        unsafe { lidar.surfaces_avx2::<true>(&hits, &mut s, &mut truth) };
                    } else {
                        lidar.surfaces::<true>(&hits, &mut s, &mut truth);
                    }
                    let b = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    let sigma = if noise.range_sigma.is_some() { b(&s.sigma) } else { vec![] };
                    let other = if noise.mixed_pixel.is_some() { b(&s.other) } else { vec![] };
                    let truth: Vec<_> =
                        truth.iter().map(|t| (t.range_m.to_bits(), t.hit)).collect();
                    ([b(&s.range), b(&s.p_surface), b(&s.p_drop), b(&s.dark), sigma, other], truth)
                };
                let ((want, want_truth), (got, got_truth)) = (run(false), run(true));
                let names = ["range", "p_surface", "p_drop", "dark", "sigma", "other"];
                for ((w, o), name) in want.iter().zip(&got).zip(names) {
                    assert_eq!(w, o, "exponents to {largest}, config {k}, {n} beams: {name}");
                }
                assert_eq!(want_truth, got_truth, "exponents to {largest}, config {k}, {n} beams");
            }
        }
    }
}
