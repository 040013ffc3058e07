//! Group `raycast`: whole-scan ray casting, reference vs rapier vs fast, on every builtin scene ×
//! sensor preset (noise-free, with labels), plus the full noisy scan through [`Lidar`].
//!
//! Names: `raycast/<preset>_<beams>/<scene>[_8legs]/<caster>`; throughput is beams per scan, so
//! criterion's element rate is beams/s and the time is per scan. Each iteration casts from the
//! next of a fixed cycle of sensor poses (the scene's robot mounts with its sensor mount, then
//! seeded poses on free floor), so no caster profits from an unchanged pose. Single-threaded.
//! The headline case is `urg_04lx_682/leon_home_apartment_8legs/fast` (target 4 µs per scan)
//! and `.../fast_noisy_scan` (target 10 µs); results go to `results/perf/raycast.md`. For the
//! `_8legs` cases, `.../noise_<terms>` time [`Lidar::measure_with`] alone on precomputed exact hits
//! with all, none or one of the noise terms on, and `.../fast_scan_into_noise_off` the whole
//! `scan_into` (cast, REP-117 limits, truth) with every term off, so the noisy scan's time can
//! be split into cast, noise model and bookkeeping.
//!
//! `.../rapier_query_pipeline` calibrates the machine against the and
//! `shared/REFERENCE.md`'s figures, which are for rapier's query pipeline alone (about 9,000
//! scans/s, 109 µs): a world of only the shapes visible at the scan height (and the legs), no
//! filter predicate, no normals, no labels, just `cast_ray` per beam. Our `rapier` caster does
//! more (the height filter, normals, the collider → label lookup), so it is slower.

use criterion::{Criterion, Throughput};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rapier2d::math::Vector as RVec;
use rapier2d::prelude::Ray;
use scanbench_sim::cast::fast::FastCaster;
use scanbench_sim::cast::rapier::RapierCaster;
use scanbench_sim::cast::reference::ReferenceCaster;
use scanbench_sim::cast::{CastHit, Caster};
use scanbench_sim::lidar::{Lidar, LidarConfig, NoiseConfig, NoiseScratch, ScanBuffers};
use scanbench_sim::plane::{Disc, PlanarScene};
use scanbench_sim::scene::Scene;
use scanbench_sim::world::World;
use scanbench_types::{HitKind, Point2, Pose2};
use std::f64::consts::PI;
use std::hint::black_box;

/// The group every case is benchmarked in.
type Group<'a> = criterion::BenchmarkGroup<'a, criterion::measurement::WallTime>;

/// Sensor poses per case, cycled through by the iterations.
const POSES: usize = 16;

/// One scene as the casters see it.
struct Case {
    name: String,
    scene: Scene,
    world: World,
    /// Only the shapes visible at `height_m`, and the legs: rapier's query pipeline alone.
    visible_world: World,
    planar: PlanarScene,
    height_m: f64,
    poses: Vec<Pose2>,
}

/// Four people, two 6 cm leg discs each, standing in the scene's spawn areas.
fn add_legs(world: &mut World, scene: &Scene) {
    let material = scene.material_id("cloth").unwrap_or(0);
    for person in 0..4u32 {
        let Some(area) = scene.spawn_areas.get(person as usize % scene.spawn_areas.len().max(1))
        else {
            return;
        };
        let n = area.polygon.len() as f64;
        let centre = area.polygon.iter().fold(Point2::new(0.0, 0.0), |c, &p| c + p * (1.0 / n));
        let centre = centre + Point2::new(0.3 * f64::from(person), 0.2 * f64::from(person));
        for (label, dx) in
            [(HitKind::LeftLeg { person }, -0.1), (HitKind::RightLeg { person }, 0.1)]
        {
            let id = world.add_disc(label, 0.06, 0.0, 0.9, material).expect("valid leg");
            world
                .set_mover_pose(id, Pose2::new(centre.x + dx, centre.y, 0.0))
                .expect("finite pose");
        }
    }
}

/// Signed crossings of the +x ray from `p` by one-sided edges: non-zero inside an outline.
fn winding_number(planar: &PlanarScene, p: Point2) -> i32 {
    let crossing = |(a, b): (Point2, Point2)| {
        let left = a.cross(b) > 0.0;
        i32::from(a.y <= 0.0 && b.y > 0.0 && left) - i32::from(b.y <= 0.0 && a.y > 0.0 && !left)
    };
    planar.segments.iter().filter(|s| !s.two_sided).map(|s| crossing((s.a - p, s.b - p))).sum()
}

fn case(name: &str, legs: bool) -> Case {
    let scene = Scene::builtin(name).expect("builtin scene");
    let mount = scene.sensor_mounts.first();
    let height_m = mount.map_or(0.2, |m| m.height_m);
    let mut world = World::new(&scene).expect("builtin world");
    let mut visible = scene.clone();
    visible.shapes.retain(|s| s.visible_at(height_m));
    let mut visible_world = World::new(&visible).expect("builtin world");
    if legs {
        add_legs(&mut world, &scene);
        add_legs(&mut visible_world, &scene);
    }
    visible_world.sync();
    let sensor_in_base = mount.map_or(Pose2::IDENTITY, |m| m.pose_in_base);
    let planar = world.planar_at(height_m);
    let mut poses: Vec<Pose2> =
        scene.robot_mounts.iter().map(|m| m.pose_in_world.compose(&sensor_in_base)).collect();
    let mut rng = StdRng::seed_from_u64(0x00ca_57be);
    let b = scene.bounds;
    while poses.len() < POSES {
        let p = Point2::new(rng.random_range(b.min.x..b.max.x), rng.random_range(b.min.y..b.max.y));
        if winding_number(&planar, p) == 0 {
            poses.push(Pose2::new(p.x, p.y, rng.random_range(-PI..PI)));
        }
    }
    poses.truncate(POSES);
    let name = if legs { format!("{name}_8legs") } else { name.to_string() };
    Case { name, scene, world, visible_world, planar, height_m, poses }
}

/// Benchmarks `caster` cycling through the case's poses.
fn bench_caster(
    g: &mut Group<'_>,
    id: String,
    caster: &mut dyn Caster,
    lidar: &Lidar,
    poses: &[Pose2],
) {
    let (beams, max_range_m) = (lidar.beam_table(), lidar.config().range_max_m);
    let mut out: Vec<CastHit> = Vec::with_capacity(beams.len());
    let mut k = 0;
    g.bench_function(id, |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            caster.cast_scan(black_box(poses[k]), beams, max_range_m, &mut out);
            black_box(&out);
        })
    });
}

/// The `raycast` criterion group.
pub fn group(c: &mut Criterion) {
    let mut cases: Vec<Case> = Scene::builtin_names().iter().map(|n| case(n, false)).collect();
    cases.insert(1, case("leon_home_apartment", true));
    let presets = [LidarConfig::urg_04lx(), LidarConfig::s3000(), LidarConfig::utm_30lx()];
    let mut g = c.benchmark_group("raycast");
    for cfg in presets {
        let preset = format!("{}_{}", cfg.name.replace('-', "_"), cfg.beams);
        let exact = Lidar::new(cfg.clone().without_noise()).expect("valid preset");
        g.throughput(Throughput::Elements(cfg.beams as u64));
        for case in &mut cases {
            let prefix = format!("{preset}/{}", case.name);
            let mut fast = FastCaster::with_scene(&case.planar);
            bench_caster(&mut g, format!("{prefix}/fast"), &mut fast, &exact, &case.poses);
            let mut rapier = RapierCaster::new(&mut case.world, case.height_m);
            bench_caster(&mut g, format!("{prefix}/rapier"), &mut rapier, &exact, &case.poses);
            bench_query_pipeline(&mut g, &prefix, case, &exact);
            let mut reference = ReferenceCaster::new(&case.planar);
            bench_caster(
                &mut g,
                format!("{prefix}/reference"),
                &mut reference,
                &exact,
                &case.poses,
            );
            if case.name.ends_with("_8legs") {
                bench_moving_legs(&mut g, &prefix, case, &exact);
                bench_noisy_scan(&mut g, &prefix, case, cfg.clone());
                bench_noise_terms(&mut g, &prefix, case, &cfg);
            }
        }
    }
    g.finish();
}

/// Rapier's query pipeline alone (see the module docs): `cast_ray` per beam on the world of the
/// visible shapes, the range kept as f32.
fn bench_query_pipeline(g: &mut Group<'_>, prefix: &str, case: &Case, lidar: &Lidar) {
    let (beams, max_range_m) = (lidar.beam_table(), lidar.config().range_max_m);
    let pipeline = case.visible_world.physics().query_pipeline();
    let max_toi = max_range_m.min(f64::from(f32::MAX)) as f32;
    let cast = |pose: Pose2, ranges: &mut [f32]| {
        let origin = RVec::new(pose.x_m as f32, pose.y_m as f32);
        let (s, c) = pose.yaw_rad.sin_cos();
        for ((range, &bc), &bs) in ranges.iter_mut().zip(beams.cos()).zip(beams.sin()) {
            let dir = RVec::new((c * bc - s * bs) as f32, (s * bc + c * bs) as f32);
            let hit = pipeline.cast_ray(&Ray::new(origin, dir), max_toi, false);
            *range = hit.map_or(f32::INFINITY, |(_, t)| t);
        }
    };
    let mut ranges = vec![f32::INFINITY; beams.len()];
    // The same ranges as our rapier caster on the whole world, or the calibration means nothing.
    let mut full = RapierCaster::try_from_synced(&case.world, case.height_m).expect("world synced");
    let mut hits = Vec::new();
    for &pose in &case.poses {
        cast(pose, &mut ranges);
        full.cast_scan(pose, beams, max_range_m, &mut hits);
        for (k, (&r, hit)) in ranges.iter().zip(&hits).enumerate() {
            let r = if f64::from(r) <= max_range_m { f64::from(r) } else { f64::INFINITY };
            assert_eq!(r, hit.range_m, "{prefix}: beam {k} from {pose:?}");
        }
    }
    let mut k = 0;
    g.bench_function(format!("{prefix}/rapier_query_pipeline"), |b| {
        b.iter(|| {
            k = (k + 1) % case.poses.len();
            cast(black_box(case.poses[k]), &mut ranges);
            black_box(&ranges);
        })
    });
}

/// The fast caster when the legs move every scan: `set_scene` (segments unchanged, discs new)
/// before each cast.
fn bench_moving_legs(g: &mut Group<'_>, prefix: &str, case: &Case, lidar: &Lidar) {
    let (beams, max_range_m) = (lidar.beam_table(), lidar.config().range_max_m);
    let mut fast = FastCaster::with_scene(&case.planar);
    let mut scene = case.planar.clone();
    let legs: Vec<Disc> = scene.discs.clone();
    let mut out = Vec::with_capacity(beams.len());
    let mut k = 0;
    g.bench_function(format!("{prefix}/fast_moving_legs"), |b| {
        b.iter(|| {
            k = (k + 1) % case.poses.len();
            let step = 0.01 * k as f64;
            for (moved, leg) in scene.discs.iter_mut().zip(&legs) {
                moved.center = leg.center + Point2::new(step, -step);
            }
            fast.set_scene(black_box(&scene));
            fast.cast_scan(black_box(case.poses[k]), beams, max_range_m, &mut out);
            black_box(&out);
        })
    });
}

/// The full scan with the preset's noise model: [`Lidar::scan_into`] through the fast caster.
fn bench_noisy_scan(g: &mut Group<'_>, prefix: &str, case: &Case, cfg: LidarConfig) {
    let lidar = Lidar::new(cfg).expect("valid preset").with_materials(&case.scene.materials);
    let mut fast = FastCaster::with_scene(&case.planar);
    let mut rng = StdRng::seed_from_u64(7);
    let mut buf = ScanBuffers::default();
    let mut k = 0;
    g.bench_function(format!("{prefix}/fast_noisy_scan"), |b| {
        b.iter(|| {
            k = (k + 1) % case.poses.len();
            let stamp_s = 0.1 * k as f64;
            lidar.scan_into(&mut fast, black_box(case.poses[k]), stamp_s, &mut rng, &mut buf);
            black_box(&buf.scan);
        })
    });
}

/// [`Lidar::measure_with`] alone on the exact hits of the case's poses (precomputed with the fast
/// caster), with the preset's noise terms all on, all off, or one at a time; and the whole
/// [`Lidar::scan_into`] with every term off.
fn bench_noise_terms(g: &mut Group<'_>, prefix: &str, case: &Case, cfg: &LidarConfig) {
    let full = cfg.noise;
    let off = NoiseConfig::off();
    let variants = [
        ("noise_all", full),
        ("noise_none", off),
        ("noise_mixed_pixel_only", NoiseConfig { mixed_pixel: full.mixed_pixel, ..off }),
        ("noise_dropout_only", NoiseConfig { dropout: full.dropout, ..off }),
        ("noise_range_sigma_only", NoiseConfig { range_sigma: full.range_sigma, ..off }),
        ("noise_quantise_only", NoiseConfig { quantise: full.quantise, ..off }),
    ];
    let exact = Lidar::new(cfg.clone().without_noise()).expect("valid preset");
    let mut fast = FastCaster::with_scene(&case.planar);
    let hits: Vec<Vec<CastHit>> = case
        .poses
        .iter()
        .map(|&p| {
            let mut out = Vec::new();
            fast.cast_scan(p, exact.beam_table(), cfg.range_max_m, &mut out);
            out
        })
        .collect();
    for (name, noise) in variants {
        let lidar = Lidar::new(LidarConfig { noise, ..cfg.clone() })
            .expect("valid preset")
            .with_materials(&case.scene.materials);
        let mut rng = StdRng::seed_from_u64(7);
        let (mut ranges, mut intensities) = (Vec::new(), Vec::new());
        let mut scratch = NoiseScratch::default();
        let mut k = 0;
        g.bench_function(format!("{prefix}/{name}"), |b| {
            b.iter(|| {
                k = (k + 1) % hits.len();
                let hits = black_box(&hits[k]);
                lidar.measure_with(hits, &mut rng, &mut scratch, &mut ranges, &mut intensities);
                black_box(&ranges);
            })
        });
    }
    let lidar = exact.with_materials(&case.scene.materials);
    let mut rng = StdRng::seed_from_u64(7);
    let mut buf = ScanBuffers::default();
    let mut k = 0;
    g.bench_function(format!("{prefix}/fast_scan_into_noise_off"), |b| {
        b.iter(|| {
            k = (k + 1) % case.poses.len();
            let stamp_s = 0.1 * k as f64;
            lidar.scan_into(&mut fast, black_box(case.poses[k]), stamp_s, &mut rng, &mut buf);
            black_box(&buf.scan);
        })
    });
}
