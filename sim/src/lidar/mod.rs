//! Planar LIDAR models: configuration with presets, the noise model, and [`Lidar::scan`], which
//! casts a whole scan through any [`Caster`](crate::cast::Caster) and returns a
//! `sensor_msgs/LaserScan`-shaped [`LaserScan`](scanbench_types::LaserScan) together with the
//! exact per-beam [`ScanTruth`](scanbench_types::ScanTruth).
//!
//! ```
//! use rand::{SeedableRng, rngs::StdRng};
//! use scanbench_sim::{cast::rapier::RapierCaster, lidar::{Lidar, LidarConfig}, scene::Scene, world::World};
//! use scanbench_types::Pose2;
//!
//! let scene = Scene::builtin("leon_home_apartment").unwrap();
//! let mut world = World::new(&scene).unwrap();
//! let lidar = Lidar::new(LidarConfig::urg_04lx()).unwrap().with_materials(world.materials());
//! let mut caster = RapierCaster::new(&mut world, lidar.config().height_m);
//! let mut rng = StdRng::seed_from_u64(7);
//! let robot = scene.robot_mount("living_room").unwrap().pose_in_world;
//! let (scan, truth) = lidar.scan(&mut caster, robot, 0.0, &mut rng);
//! assert_eq!(scan.ranges.len(), 682);
//! assert_eq!(truth.beams.len(), 682);
//! ```

mod config;
pub mod noise;
mod rng;
mod scan;
mod ziggurat;

pub use config::LidarConfig;
pub use noise::{DropoutConfig, MixedPixelConfig, NoiseConfig, RangeSigma};
pub use scan::{Lidar, NoiseScratch, ScanBuffers};

/// Why a sensor configuration is unusable.
#[derive(Debug, thiserror::Error)]
pub enum LidarError {
    /// [`LidarConfig::preset`] does not know the name.
    #[error("unknown sensor preset `{name}` (available: {available})")]
    UnknownPreset {
        /// The name asked for.
        name: String,
        /// Known preset names, comma-separated.
        available: String,
    },
    /// The configuration TOML is malformed or has unknown fields.
    #[error("{origin}: {message}")]
    Toml {
        /// File name or label.
        origin: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A field has an impossible value.
    #[error("{}sensor \"{sensor}\": field `{field}`: {reason}", origin.as_deref().map(|o| format!("{o}: ")).unwrap_or_default())]
    Invalid {
        /// File the config came from, if any.
        origin: Option<String>,
        /// The config's `name`.
        sensor: String,
        /// Which field.
        field: String,
        /// What is wrong.
        reason: String,
    },
}
