//! Scenarios: everything one recording needs (scene, people, pallets, robot, sensor, RTLS,
//! duration, seed), as a TOML/JSON-serialisable description that is validated before anything
//! runs.
//!
//! Places are either a scene waypoint name (`"p3"`) or coordinates (`[1.3, 0.76]`). Every
//! inconsistency (a person inside a wall, a waypoint outside the map, more tagged people than
//! the KIO system has tags, a zero duration, an unknown room or mount) is reported with its place:
//!
//! ```
//! use scanbench_sim::scenario::Scenario;
//! let src = r#"
//! scene = "leon_home_corridor"
//! seed = 1
//! frames = 5
//! robot = { mount = "x0_3" }
//! sensor = { preset = "urg-04lx", mount = "front_laser" }
//! [[people]]
//! id = 1
//! start = "p1"
//! [[people]]
//! id = 2
//! start = [30.0, 1.0]
//! "#;
//! let scenario = Scenario::from_toml_str(src, "demo.toml").unwrap();
//! let err = scenario.resolve().unwrap_err().to_string();
//! assert!(err.starts_with("people[1].start: (30, 1) is outside the map"), "{err}");
//! ```

mod error;
pub mod recipe;
mod resolve;
mod spawn;

pub use error::{Result, ScenarioError};
pub(crate) use resolve::stream;
pub use resolve::{LEG_PLANE_HEIGHT_M, Resolved};

use crate::agents::{OdometryNoise, PalletSpec};
use scanbench_types::{Point2, Pose2};
use serde::{Deserialize, Serialize};

/// One recording's description. See the [module docs](self).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Label (the recording's name in a dataset).
    #[serde(default)]
    pub name: String,
    /// Builtin scene name or path to a scene file.
    pub scene: String,
    /// Seed of every random draw of the recording.
    pub seed: u64,
    /// Length in seconds (frames = round(duration · sensor rate)); give this or `frames`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Number of scans; give this or `duration_s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames: Option<u32>,
    /// People placed one by one.
    #[serde(default)]
    pub people: Vec<PersonEntry>,
    /// People placed at random in a room (ids follow the listed people's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crowd: Option<CrowdSpec>,
    /// Euro pallets.
    #[serde(default)]
    pub pallets: Vec<PalletSpec>,
    /// The robot carrying the sensor.
    pub robot: RobotSpec,
    /// The LIDAR.
    pub sensor: SensorSpec,
    /// Whether the KIO RTLS runs (tagged people need it).
    #[serde(default)]
    pub rtls: bool,
}

/// A point: a scene waypoint by name or world coordinates in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Place {
    /// A waypoint of the scene.
    Named(String),
    /// `[x, y]`, world, metres.
    At([f64; 2]),
}

impl Place {
    /// Coordinates as given (`None` for a name).
    pub fn coordinates(&self) -> Option<Point2> {
        match self {
            Place::Named(_) => None,
            Place::At([x, y]) => Some(Point2::new(*x, *y)),
        }
    }
}

/// One person.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonEntry {
    /// Person id (leg labels, truth rows).
    pub id: u32,
    /// Where the person starts.
    pub start: Place,
    /// Initial facing, radians.
    #[serde(default)]
    pub yaw_rad: f64,
    /// How the person moves.
    #[serde(default)]
    pub motion: PersonMotion,
    /// Carries a KIO tag.
    #[serde(default)]
    pub tagged: bool,
}

/// How a listed person moves.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum PersonMotion {
    /// Stands at the start.
    #[default]
    Standing,
    /// Walks a route.
    Waypoints {
        /// Route points.
        points: Vec<Place>,
        /// Start over after the last point.
        #[serde(default)]
        looped: bool,
    },
    /// Walks to random goals inside a room of the scene.
    RandomGoals {
        /// Room name.
        room: String,
        /// Shortest pause at a goal, seconds.
        #[serde(default = "default_min_pause_s")]
        min_pause_s: f64,
        /// Longest pause at a goal, seconds.
        #[serde(default = "default_max_pause_s")]
        max_pause_s: f64,
    },
}

fn default_min_pause_s() -> f64 {
    0.5
}

fn default_max_pause_s() -> f64 {
    3.0
}

/// People drawn at random free spots of a room.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrowdSpec {
    /// How many.
    pub count: u32,
    /// Room name; people start in its spawn area (or the room when it has none).
    pub room: String,
    /// Whether they walk to random goals in the room (else they stand).
    #[serde(default)]
    pub walking: bool,
    /// How many of them (the first ones) carry tags.
    #[serde(default)]
    pub tagged: u32,
}

/// The robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Start at this robot mount of the scene...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mount: Option<String>,
    /// ...or at this pose.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<Pose2>,
    /// How it moves.
    #[serde(default)]
    pub motion: RobotMotionSpec,
    /// Odometry noise (a typical base when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub odometry_noise: Option<OdometryNoise>,
    /// Footprint radius people keep clear of, metres.
    #[serde(default = "default_robot_radius_m")]
    pub radius_m: f64,
}

fn default_robot_radius_m() -> f64 {
    0.3
}

/// How the robot moves.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum RobotMotionSpec {
    /// Stands still.
    #[default]
    Still,
    /// Follows a path at constant speed, then stops.
    Path {
        /// Path points after the start.
        waypoints: Vec<Place>,
        /// Forward speed, m/s.
        speed_mps: f64,
    },
}

/// The LIDAR.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Preset name (`urg-04lx`, `s3000`, `utm-30lx`).
    pub preset: String,
    /// Sensor mount of the scene (pose on the robot and scan height).
    pub mount: String,
    /// Whether the preset's noise model is on.
    #[serde(default = "yes")]
    pub noise: bool,
}

fn yes() -> bool {
    true
}

impl Scenario {
    /// Parses TOML; `origin` labels errors. Call [`Scenario::resolve`] to validate.
    pub fn from_toml_str(src: &str, origin: &str) -> Result<Scenario> {
        toml::from_str(src).map_err(|e| ScenarioError::Toml {
            origin: origin.to_string(),
            message: e.to_string().trim().to_string(),
        })
    }

    /// Reads a TOML scenario file.
    pub fn from_path(path: &std::path::Path) -> Result<Scenario> {
        let origin = path.display().to_string();
        let src = std::fs::read_to_string(path)
            .map_err(|source| ScenarioError::Io { path: origin.clone(), source })?;
        Self::from_toml_str(&src, &origin)
    }
}

/// Derives an independent seed for sub-stream `stream` of `seed` (SplitMix64 finaliser).
pub fn derive_seed(seed: u64, stream: u64) -> u64 {
    let mut z =
        seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(0x632B_E59B_D9B4_E019);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests;
