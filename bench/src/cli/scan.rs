//! `scanbench scan`: one LIDAR scan of a scene from a robot mount or a given pose, printed as a
//! summary and optionally written with its per-beam ground truth.
//!
//! ```text
//! scanbench scan --scene leon_home_apartment --sensor urg-04lx [--mount NAME | --pose X,Y,YAW]
//!                [--seed N] [--no-noise] [--caster rapier|fast] [--out scan.json|scan.csv]
//! ```

use anyhow::{Context as _, bail};
use rand::{SeedableRng, rngs::StdRng};
use scanbench_sim::cast::fast::FastCaster;
use scanbench_sim::cast::rapier::RapierCaster;
use scanbench_sim::lidar::{Lidar, LidarConfig};
use scanbench_sim::scene::{Scene, SensorMount};
use scanbench_sim::world::World;
use scanbench_types::{HitKind, LaserScan, Pose2, ScanTruth};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Which ray caster computes the exact hits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CasterChoice {
    /// rapier2d's query pipeline (the reference).
    Rapier,
    /// The whole-scan fast caster.
    Fast,
}

/// Where the robot stands and which sensor it carries; shared by `scan` and `render`.
#[derive(Debug, Clone, clap::Args)]
pub struct SetupArgs {
    /// Builtin scene name (leon_home_apartment, leon_home_corridor, emaro_lab) or a scene TOML path.
    #[arg(long, default_value = "leon_home_apartment")]
    pub scene: String,
    /// Sensor preset (urg-04lx, s3000, utm-30lx) or a sensor config TOML path. Default: the
    /// sensor of the chosen sensor mount, else urg-04lx.
    #[arg(long)]
    pub sensor: Option<String>,
    /// Robot mount of the scene to stand at (default: the scene's first).
    #[arg(long, conflicts_with = "pose")]
    pub mount: Option<String>,
    /// base_link pose in the world instead of a mount: `x_m,y_m,yaw_rad`.
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    pub pose: Option<Pose2>,
    /// Sensor mount on the robot (default: the first whose sensor matches --sensor, else the
    /// first, else the sensor at base_link with the preset's height).
    #[arg(long)]
    pub sensor_mount: Option<String>,
    /// Seed of the noise model.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Switch every noise term off (exact ranges, only REP-117 limits).
    #[arg(long)]
    pub no_noise: bool,
    /// Ray caster.
    #[arg(long, value_enum, default_value_t = CasterChoice::Rapier)]
    pub caster: CasterChoice,
}

/// Arguments of `scanbench scan`.
#[derive(Debug, clap::Args)]
pub struct ScanArgs {
    /// Scene, robot, sensor and noise.
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Time stamp of the scan, seconds.
    #[arg(long, default_value_t = 0.0)]
    pub stamp_s: f64,
    /// Write the scan and its per-beam labels: `.json` (REP-117 specials as the strings
    /// "inf", "-inf", "nan") or `.csv` (one row per beam).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `x,y,yaw` → pose.
pub fn parse_pose(s: &str) -> Result<Pose2, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>().map_err(|e| format!("`{t}`: {e}")))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [x, y, yaw] if x.is_finite() && y.is_finite() && yaw.is_finite() => {
            Ok(Pose2::new(x, y, yaw))
        }
        [_, _, _] => Err("pose values must be finite".into()),
        _ => Err(format!("expected x_m,y_m,yaw_rad, got {} values", v.len())),
    }
}

/// A resolved setup: the scene, its world, the sensor and its pose.
pub struct Setup {
    /// The scene.
    pub scene: Scene,
    /// Its world.
    pub world: World,
    /// The sensor (materials attached, height from the mount).
    pub lidar: Lidar,
    /// Human-readable robot placement (`mount "kitchen"` or `pose`).
    pub placement: String,
    /// base_link in the world.
    pub robot_in_world: Pose2,
    /// The laser frame in the world.
    pub sensor_in_world: Pose2,
}

fn load_sensor(name: &str) -> anyhow::Result<LidarConfig> {
    if name.ends_with(".toml") || Path::new(name).is_file() {
        let src = std::fs::read_to_string(name).with_context(|| format!("reading {name}"))?;
        Ok(LidarConfig::from_toml_str(&src, name)?)
    } else {
        Ok(LidarConfig::preset(name)?)
    }
}

impl Setup {
    /// Resolves `args` (scene, world, sensor, poses).
    pub fn new(args: &SetupArgs) -> anyhow::Result<Self> {
        let scene = Scene::from_name_or_path(&args.scene)?;
        let world = World::new(&scene).with_context(|| format!("building {}", scene.origin))?;
        let (placement, robot_in_world) = match (&args.pose, &args.mount) {
            (Some(p), _) => ("pose".to_string(), *p),
            (None, Some(m)) => {
                let mount = scene.robot_mount(m).with_context(|| {
                    let known: Vec<_> =
                        scene.robot_mounts.iter().map(|m| m.name.as_str()).collect();
                    format!(
                        "scene {} has no robot mount `{m}` (known: {})",
                        scene.name,
                        known.join(", ")
                    )
                })?;
                (format!("mount \"{m}\""), mount.pose_in_world)
            }
            (None, None) => match scene.robot_mounts.first() {
                Some(m) => (format!("mount \"{}\"", m.name), m.pose_in_world),
                None => bail!("scene {} has no robot mounts: give --pose", scene.name),
            },
        };
        let sensor_mount: Option<&SensorMount> = match &args.sensor_mount {
            Some(n) => {
                Some(scene.sensor_mount(n).with_context(|| format!("no sensor mount `{n}`"))?)
            }
            None => {
                let wanted = args.sensor.as_deref();
                scene
                    .sensor_mounts
                    .iter()
                    .find(|m| wanted.is_some() && m.sensor.as_deref() == wanted)
                    .or_else(|| if wanted.is_none() { scene.sensor_mounts.first() } else { None })
            }
        };
        let sensor_name = args
            .sensor
            .clone()
            .or_else(|| sensor_mount.and_then(|m| m.sensor.clone()))
            .unwrap_or_else(|| "urg-04lx".to_string());
        let mut cfg = load_sensor(&sensor_name)?;
        if args.no_noise {
            cfg = cfg.without_noise();
        }
        let mut sensor_in_base = Pose2::IDENTITY;
        if let Some(m) = sensor_mount {
            cfg.height_m = m.height_m;
            sensor_in_base = m.pose_in_base;
        }
        let lidar = Lidar::new(cfg)?.with_materials(world.materials());
        let sensor_in_world = robot_in_world.compose(&sensor_in_base);
        Ok(Self { scene, world, lidar, placement, robot_in_world, sensor_in_world })
    }

    /// Casts one scan with the chosen caster.
    pub fn scan(
        &mut self,
        caster: CasterChoice,
        seed: u64,
        stamp_s: f64,
    ) -> (LaserScan, ScanTruth) {
        let mut rng = StdRng::seed_from_u64(seed);
        let h = self.lidar.config().height_m;
        match caster {
            CasterChoice::Rapier => {
                let mut c = RapierCaster::new(&mut self.world, h);
                self.lidar.scan(&mut c, self.sensor_in_world, stamp_s, &mut rng)
            }
            CasterChoice::Fast => {
                let mut c = FastCaster::with_scene(&self.world.planar_at(h));
                self.lidar.scan(&mut c, self.sensor_in_world, stamp_s, &mut rng)
            }
        }
    }
}

/// The label's name and id, e.g. `("left_leg", Some(3))`.
pub fn hit_name(hit: &HitKind) -> (&'static str, Option<u32>) {
    match *hit {
        HitKind::Nothing => ("nothing", None),
        HitKind::Wall => ("wall", None),
        HitKind::Furniture => ("furniture", None),
        HitKind::LeftLeg { person } => ("left_leg", Some(person)),
        HitKind::RightLeg { person } => ("right_leg", Some(person)),
        HitKind::Pallet { pallet } => ("pallet", Some(pallet)),
        HitKind::Object { object } => ("object", Some(object)),
    }
}

fn pose_str(p: &Pose2) -> String {
    format!("({:.3}, {:.3}, {:.1}°)", p.x_m, p.y_m, p.yaw_rad.to_degrees())
}

/// The printed summary of a scan.
pub fn summary(setup: &Setup, args: &SetupArgs, scan: &LaserScan, truth: &ScanTruth) -> String {
    let c = setup.lidar.config();
    let noise = if args.no_noise { "off".to_string() } else { format!("on, seed {}", args.seed) };
    let count = |f: &dyn Fn(f32) -> bool| scan.ranges.iter().filter(|&&r| f(r)).count();
    let valid: Vec<f32> = scan.ranges.iter().copied().filter(|r| r.is_finite()).collect();
    let (lo, hi) = valid.iter().fold((f32::INFINITY, 0f32), |(a, b), &r| (a.min(r), b.max(r)));
    let mut hits: BTreeMap<&str, usize> = BTreeMap::new();
    for b in &truth.beams {
        *hits.entry(hit_name(&b.hit).0).or_default() += 1;
    }
    let hits: Vec<String> = hits.iter().map(|(k, v)| format!("{k} {v}")).collect();
    format!(
        "scene    {} ({})\nsensor   {} : {} beams, {:.3}..{:.3} rad, {}-{} m, {} Hz, plane at {:.2} m; noise {noise}\n\
         robot    {} base_link {}; laser {}\n\
         returns  {} valid ({:.3}..{:.3} m), {} +inf (no return), {} -inf (too close), {} NaN (invalid)\n\
         truth    {}",
        setup.scene.name,
        setup.scene.origin,
        c.name,
        c.beams,
        c.angle_min_rad,
        c.angle_max_rad(),
        short(c.range_min_m),
        short(c.range_max_m),
        short(c.rate_hz),
        c.height_m,
        setup.placement,
        pose_str(&setup.robot_in_world),
        pose_str(&setup.sensor_in_world),
        valid.len(),
        if valid.is_empty() { 0.0 } else { lo },
        hi,
        count(&|r| r == f32::INFINITY),
        count(&|r| r == f32::NEG_INFINITY),
        count(&|r| r.is_nan()),
        hits.join(", "),
    )
}

/// An `f32` as the `f64` with the same shortest decimal form (`1.171`, not `1.1710000038`).
fn f32_json(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(v as f64)
}

/// `16.667` rather than `16.666666666666668`, `10` rather than `10.000`.
fn short(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A range for JSON: a number, or "inf" / "-inf" / "nan".
fn json_range(r: f32) -> Value {
    if r.is_finite() {
        json!(f32_json(r))
    } else if r.is_nan() {
        json!("nan")
    } else if r > 0.0 {
        json!("inf")
    } else {
        json!("-inf")
    }
}

/// The scan and its truth as one JSON document.
pub fn to_json(setup: &Setup, args: &SetupArgs, scan: &LaserScan, truth: &ScanTruth) -> Value {
    let beams: Vec<Value> = truth
        .beams
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let (kind, id) = hit_name(&b.hit);
            json!({ "beam": i, "exact_range_m": json_range(b.range_m), "hit": kind, "id": id })
        })
        .collect();
    json!({
        "scene": setup.scene.name,
        "sensor": setup.lidar.config(),
        "noise": !args.no_noise,
        "seed": args.seed,
        "robot_in_world": setup.robot_in_world,
        "sensor_in_world": setup.sensor_in_world,
        "scan": {
            "stamp_s": scan.stamp_s,
            "frame_id": scan.frame_id,
            "angle_min": f32_json(scan.angle_min),
            "angle_max": f32_json(scan.angle_max),
            "angle_increment": f32_json(scan.angle_increment),
            "time_increment": f32_json(scan.time_increment),
            "scan_time": f32_json(scan.scan_time),
            "range_min": f32_json(scan.range_min),
            "range_max": f32_json(scan.range_max),
            "ranges": scan.ranges.iter().map(|&r| json_range(r)).collect::<Vec<_>>(),
            "intensities": scan.intensities.iter().map(|&v| f32_json(v)).collect::<Vec<_>>(),
        },
        "truth": beams,
    })
}

/// One CSV row per beam: measured and exact range, label and id.
pub fn write_csv(path: &Path, scan: &LaserScan, truth: &ScanTruth) -> anyhow::Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    w.write_record(["beam", "angle_rad", "range_m", "intensity", "exact_range_m", "hit", "id"])?;
    for (i, (r, b)) in scan.ranges.iter().zip(&truth.beams).enumerate() {
        let (kind, id) = hit_name(&b.hit);
        let intensity = scan.intensities.get(i).map_or(String::new(), |v| v.to_string());
        w.write_record([
            i.to_string(),
            format!("{:.9}", scan.beam_angle(i)),
            r.to_string(),
            intensity,
            b.range_m.to_string(),
            kind.to_string(),
            id.map_or(String::new(), |v| v.to_string()),
        ])?;
    }
    w.flush()?;
    Ok(())
}

/// Runs `scanbench scan`.
pub fn run(args: ScanArgs) -> anyhow::Result<()> {
    let mut setup = Setup::new(&args.setup)?;
    let (scan, truth) = setup.scan(args.setup.caster, args.setup.seed, args.stamp_s);
    println!("{}", summary(&setup, &args.setup, &scan, &truth));
    if let Some(out) = &args.out {
        match out.extension().and_then(|e| e.to_str()) {
            Some("csv") => write_csv(out, &scan, &truth)?,
            Some("json") => {
                let doc = to_json(&setup, &args.setup, &scan, &truth);
                std::fs::write(out, serde_json::to_string_pretty(&doc)? + "\n")
                    .with_context(|| format!("writing {}", out.display()))?;
            }
            _ => bail!("--out must end in .json or .csv: {}", out.display()),
        }
        println!("wrote    {}", out.display());
    }
    Ok(())
}
