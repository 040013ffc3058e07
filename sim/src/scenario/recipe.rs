//! Dataset recipes: a TOML description that expands deterministically into many [`Scenario`]s,
//! each with a seed derived from the dataset seed and its index.
//!
//! Recording `i` depends only on the recipe, the dataset seed and `i`, so the first `k`
//! recordings of a run are those of any larger run, and a shard of the index range is exactly
//! that slice of the whole.

use super::error::{Result, ScenarioError};
use super::{CrowdSpec, Place, RobotMotionSpec, RobotSpec, Scenario, SensorSpec, derive_seed};
use crate::agents::{Pallet, PalletSpec};
use crate::scene::Scene;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use scanbench_types::{Point2, Pose2};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};

/// The recipes shipped in `scenes/recipes/`: `(name, TOML source)`.
const BUILTIN: &[(&str, &str)] = &[
    ("petra_v1", include_str!("../../../scenes/recipes/petra_v1.toml")),
    ("petra_v2", include_str!("../../../scenes/recipes/petra_v2.toml")),
    ("corridor_eval", include_str!("../../../scenes/recipes/corridor_eval.toml")),
    ("pallet_scans", include_str!("../../../scenes/recipes/pallet_scans.toml")),
    ("pallet_tracks", include_str!("../../../scenes/recipes/pallet_tracks.toml")),
];

/// A dataset recipe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recipe {
    /// Recipe name.
    pub name: String,
    /// What the dataset mirrors.
    #[serde(default)]
    pub description: String,
    /// Number of recordings.
    pub recordings: u32,
    /// Frames of every recording; or give `total_frames`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames_per_recording: Option<u32>,
    /// Frames of the whole dataset, split as evenly as possible (earlier recordings get the
    /// remainder).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub total_frames: Option<u64>,
    /// How recordings are made.
    pub generator: Generator,
}

/// Size overrides (`--recordings`, `--frames-per-recording`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Overrides {
    /// Number of recordings instead of the recipe's (the first ones of the full expansion).
    pub recordings: Option<u32>,
    /// Frames per recording instead of the recipe's.
    pub frames_per_recording: Option<u32>,
}

/// A room with the robot mount that looks into it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoomMount {
    /// Room name.
    pub room: String,
    /// Robot mount name.
    pub mount: String,
}

/// One fixed recording: people standing at named points, seen from a mount.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedRecording {
    /// Robot mount.
    pub mount: String,
    /// Waypoints where people stand (ids 1, 2, ... in this order).
    #[serde(default)]
    pub standing_at: Vec<String>,
}

/// How a recipe makes its recordings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Generator {
    /// PeTra style: robot still at a room's mount, people walking or standing in that room.
    Rooms {
        /// Scene.
        scene: String,
        /// Rooms, used in turn.
        rooms: Vec<RoomMount>,
        /// Fewest people per recording.
        people_min: u32,
        /// Most people per recording.
        people_max: u32,
        /// Everyone carries a KIO tag (RTLS on).
        tagged: bool,
        /// Probability that a recording's people walk (else they stand).
        walking_fraction: f64,
        /// Sensor.
        sensor: SensorSpec,
    },
    /// A list of fixed recordings (the corridor evaluation).
    Fixed {
        /// Scene.
        scene: String,
        /// Sensor.
        sensor: SensorSpec,
        /// Recording `i` is `list[i]`.
        list: Vec<FixedRecording>,
    },
    /// Scans from random poses of the pallet floor, with a pallet ahead or none.
    PalletScans {
        /// Scene.
        scene: String,
        /// Spawn area robot and pallet must lie in.
        area: String,
        /// Sensor.
        sensor: SensorSpec,
        /// Probability a recording has a pallet.
        pallet_fraction: f64,
        /// Pallet centre distance range ahead of the robot, metres.
        distance_m: [f64; 2],
    },
    /// The truck driving towards one or two pallets.
    PalletTracks {
        /// Scene.
        scene: String,
        /// Start mounts, used in turn (each faces the pallet floor).
        mounts: Vec<String>,
        /// Sensor.
        sensor: SensorSpec,
        /// Distance driven, metres.
        drive_m: f64,
        /// Distance from the start to the pallet centre, metres.
        pallet_distance_m: f64,
        /// Paths per pallet count (recordings alternate one pallet / two pallets by blocks).
        paths_per_variant: u32,
    },
}

impl Recipe {
    /// A shipped recipe by name (see [`Recipe::builtin_names`]).
    pub fn builtin(name: &str) -> Result<Recipe> {
        let (_, src) =
            BUILTIN.iter().find(|(n, _)| *n == name).ok_or_else(|| ScenarioError::Unknown {
                place: "recipe".into(),
                what: "recipe",
                name: name.to_string(),
                available: Self::builtin_names().join(", "),
            })?;
        Self::from_toml_str(src, &format!("scenes/recipes/{name}.toml"))
    }

    /// Names of the shipped recipes.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTIN.iter().map(|(n, _)| *n).collect()
    }

    /// A builtin name, or a path to a recipe file.
    pub fn from_name_or_path(name: &str) -> Result<Recipe> {
        if name.ends_with(".toml") {
            let src = std::fs::read_to_string(name)
                .map_err(|source| ScenarioError::Io { path: name.to_string(), source })?;
            Self::from_toml_str(&src, name)
        } else {
            Self::builtin(name)
        }
    }

    /// Parses and checks the sizes.
    pub fn from_toml_str(src: &str, origin: &str) -> Result<Recipe> {
        let r: Recipe = toml::from_str(src).map_err(|e| ScenarioError::Toml {
            origin: origin.to_string(),
            message: e.to_string().trim().to_string(),
        })?;
        if r.recordings == 0 {
            return Err(ScenarioError::invalid("recordings", "zero recordings"));
        }
        if r.frames_per_recording.is_some() == r.total_frames.is_some() {
            return Err(ScenarioError::invalid(
                "frames_per_recording",
                "give exactly one of `frames_per_recording`, `total_frames`",
            ));
        }
        Ok(r)
    }

    /// Number of recordings after `overrides`.
    pub fn recording_count(&self, overrides: Overrides) -> u32 {
        overrides.recordings.unwrap_or(self.recordings)
    }

    /// Frames of recording `index` after `overrides`.
    pub fn frames_of(&self, index: u32, overrides: Overrides) -> u32 {
        if let Some(f) = overrides.frames_per_recording.or(self.frames_per_recording) {
            return f;
        }
        let total = self.total_frames.unwrap_or(0);
        let n = u64::from(self.recordings);
        let extra = u64::from(u64::from(index) < total % n);
        (total / n + extra) as u32
    }

    /// The scenario of recording `index` for dataset seed `seed`.
    pub fn scenario(&self, seed: u64, index: u32, overrides: Overrides) -> Result<Scenario> {
        let rec_seed = derive_seed(seed, u64::from(index));
        let frames = self.frames_of(index, overrides);
        let mut rng = StdRng::seed_from_u64(derive_seed(rec_seed, 100));
        let name = format!("{}_{index:04}", self.name);
        let base = |scene: &str, sensor: &SensorSpec, robot: RobotSpec| Scenario {
            name: name.clone(),
            scene: scene.to_string(),
            seed: rec_seed,
            duration_s: None,
            frames: Some(frames),
            people: Vec::new(),
            crowd: None,
            pallets: Vec::new(),
            robot,
            sensor: sensor.clone(),
            rtls: false,
        };
        let at_mount = |mount: &str| RobotSpec {
            mount: Some(mount.to_string()),
            pose: None,
            motion: RobotMotionSpec::Still,
            odometry_noise: None,
            radius_m: 0.3,
        };
        match &self.generator {
            Generator::Rooms {
                scene,
                rooms,
                people_min,
                people_max,
                tagged,
                walking_fraction,
                sensor,
            } => {
                if rooms.is_empty() || people_min > people_max {
                    return Err(ScenarioError::invalid(
                        "generator",
                        "needs rooms and people_min <= people_max",
                    ));
                }
                let rm = &rooms[index as usize % rooms.len()];
                let count = rng.random_range(*people_min..=*people_max);
                let walking = rng.random_bool(walking_fraction.clamp(0.0, 1.0));
                let mut s = base(scene, sensor, at_mount(&rm.mount));
                s.crowd = Some(CrowdSpec {
                    count,
                    room: rm.room.clone(),
                    walking,
                    tagged: if *tagged { count } else { 0 },
                });
                s.rtls = *tagged;
                Ok(s)
            }
            Generator::Fixed { scene, sensor, list } => {
                let Some(rec) = list.get(index as usize) else {
                    return Err(ScenarioError::invalid(
                        format!("generator.list[{index}]"),
                        format!("the recipe lists only {} recordings", list.len()),
                    ));
                };
                let mut s = base(scene, sensor, at_mount(&rec.mount));
                s.people = rec
                    .standing_at
                    .iter()
                    .enumerate()
                    .map(|(k, w)| super::PersonEntry {
                        id: k as u32 + 1,
                        start: Place::Named(w.clone()),
                        yaw_rad: rng.random_range(-PI..PI),
                        motion: super::PersonMotion::Standing,
                        tagged: false,
                    })
                    .collect();
                Ok(s)
            }
            Generator::PalletScans { scene, area, sensor, pallet_fraction, distance_m } => {
                let sc = Scene::from_name_or_path(scene)?;
                let Some(region) = sc.spawn_area(area) else {
                    let names: Vec<&str> = sc.spawn_areas.iter().map(|a| a.name.as_str()).collect();
                    return Err(ScenarioError::Unknown {
                        place: "generator.area".into(),
                        what: "spawn area",
                        name: area.clone(),
                        available: names.join(", "),
                    });
                };
                let with_pallet = rng.random_bool(pallet_fraction.clamp(0.0, 1.0));
                let (lo, hi) = bbox(&region.polygon);
                for _ in 0..1000 {
                    let robot = Pose2::new(
                        rng.random_range(lo.x..hi.x),
                        rng.random_range(lo.y..hi.y),
                        rng.random_range(-PI..PI),
                    );
                    let d = rng.random_range(distance_m[0]..=distance_m[1]);
                    let bearing = rng.random_range(-0.5..0.5);
                    let c = robot
                        .transform_point(Point2::new(d * f64::cos(bearing), d * f64::sin(bearing)));
                    let pallet = Pose2::new(c.x, c.y, rng.random_range(-PI..PI));
                    let fp =
                        Pallet::new(0, pallet).map_err(ScenarioError::agent("pallet"))?.footprint();
                    let inside = region.contains(robot.translation())
                        && fp.iter().all(|&p| region.contains(p));
                    if inside {
                        let mut s = base(scene, sensor, at_pose(robot, RobotMotionSpec::Still));
                        if with_pallet {
                            s.pallets.push(pallet_at(1, pallet));
                        }
                        return Ok(s);
                    }
                }
                Err(ScenarioError::invalid(
                    "generator",
                    "cannot place robot and pallet in the area",
                ))
            }
            Generator::PalletTracks {
                scene,
                mounts,
                sensor,
                drive_m,
                pallet_distance_m,
                paths_per_variant,
            } => {
                let sc = Scene::from_name_or_path(scene)?;
                if mounts.is_empty() || *paths_per_variant == 0 {
                    return Err(ScenarioError::invalid("generator", "needs mounts and paths"));
                }
                let mount_name = &mounts[index as usize % mounts.len()];
                let Some(m) = sc.robot_mount(mount_name) else {
                    return Err(ScenarioError::invalid(
                        "generator.mounts",
                        format!("unknown robot mount `{mount_name}`"),
                    ));
                };
                let two = (index / paths_per_variant) % 2 == 1;
                let start = m.pose_in_world;
                let lateral = rng.random_range(-0.3..0.3);
                let yaw = start.yaw_rad + FRAC_PI_2 + rng.random_range(-0.15..0.15);
                let offsets: &[f64] = if two { &[-0.8, 0.8] } else { &[0.0] };
                let pallets = offsets
                    .iter()
                    .enumerate()
                    .map(|(k, off)| {
                        let c =
                            start.transform_point(Point2::new(*pallet_distance_m, lateral + off));
                        pallet_at(k as u32 + 1, Pose2::new(c.x, c.y, yaw))
                    })
                    .collect();
                let end = start.transform_point(Point2::new(*drive_m, lateral * 0.5));
                let rate = crate::lidar::LidarConfig::preset(&sensor.preset)?.rate_hz;
                let duration_s = f64::from(frames.max(2) - 1) / rate;
                let motion = RobotMotionSpec::Path {
                    waypoints: vec![Place::At([end.x, end.y])],
                    speed_mps: drive_m / duration_s,
                };
                let mut s = base(scene, sensor, at_pose(start, motion));
                s.pallets = pallets;
                Ok(s)
            }
        }
    }

    /// Every scenario, in index order.
    pub fn expand(&self, seed: u64, overrides: Overrides) -> Result<Vec<Scenario>> {
        (0..self.recording_count(overrides)).map(|i| self.scenario(seed, i, overrides)).collect()
    }
}

fn at_pose(pose: Pose2, motion: RobotMotionSpec) -> RobotSpec {
    RobotSpec { mount: None, pose: Some(pose), motion, odometry_noise: None, radius_m: 0.3 }
}

fn pallet_at(id: u32, pose_in_world: Pose2) -> PalletSpec {
    PalletSpec { id, pose_in_world, load: None, stack_count: 1 }
}

fn bbox(poly: &[Point2]) -> (Point2, Point2) {
    poly.iter().fold(
        (
            Point2::new(f64::INFINITY, f64::INFINITY),
            Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        ),
        |(lo, hi), p| {
            (Point2::new(lo.x.min(p.x), lo.y.min(p.y)), Point2::new(hi.x.max(p.x), hi.y.max(p.y)))
        },
    )
}
