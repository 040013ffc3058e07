//! Scene files: static geometry with vertical extents and materials, rooms, spawn areas,
//! waypoints, robot and sensor mounts.
//!
//! A scene is a TOML file (see `scenes/*.toml` for commented examples). Every table rejects
//! unknown fields, and every inconsistency is reported with the file, the line and column of
//! the table, the table entry (`shapes[3] "sofa"`) and the field:
//!
//! ```
//! use scanbench_sim::scene::Scene;
//! let scene = Scene::builtin("leon_home_apartment").unwrap();
//! assert!(scene.shapes.len() > 20);
//!
//! let bad = r#"
//! name = "tiny"
//! bounds_m = [0.0, 0.0, 4.0, 4.0]
//! [[materials]]
//! name = "wood"
//! reflectivity = 0.5
//! dropout_base = 0.0
//! [[shapes]]
//! type = "box"
//! name = "shelf"
//! kind = "furniture"
//! material = "wood"
//! z_min_m = 0.8
//! z_max_m = 0.6
//! center_m = [1.0, 1.0]
//! size_m = [0.5, 0.3]
//! "#;
//! let err = Scene::from_toml_str(bad, "tiny.toml").unwrap_err().to_string();
//! assert_eq!(err, "tiny.toml:8:1: shapes[0] \"shelf\": field `z_min_m`: z_min_m 0.8 > z_max_m 0.6");
//! ```

mod error;
pub mod polygon;
mod spec;
mod types;
mod validate;

pub use error::{LineCol, SceneError};
pub use types::{
    Bounds, Geometry, Material, Region, RobotMount, SceneShape, SensorMount, Waypoint,
};

use crate::plane::MaterialId;
use std::path::Path;

/// The scenes compiled into the binary: `(name, TOML source)`.
const BUILTIN: &[(&str, &str)] = &[
    ("leon_home_apartment", include_str!("../../../scenes/leon_home_apartment.toml")),
    ("leon_home_corridor", include_str!("../../../scenes/leon_home_corridor.toml")),
    ("emaro_lab", include_str!("../../../scenes/emaro_lab.toml")),
];

/// Names of [`BUILTIN`], in the same order.
const BUILTIN_NAMES: &[&str] = &["leon_home_apartment", "leon_home_corridor", "emaro_lab"];

/// A validated scene. Shapes, rooms, etc. keep the order of the file.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Scene {
    /// `name`.
    pub name: String,
    /// `description`.
    pub description: String,
    /// Where it was loaded from (file path, `builtin:<name>` or the caller's label).
    pub origin: String,
    /// The floor area, metres.
    pub bounds: Bounds,
    /// Materials; shapes refer to them by index.
    pub materials: Vec<Material>,
    /// Static shapes.
    pub shapes: Vec<SceneShape>,
    /// Named rooms.
    pub rooms: Vec<Region>,
    /// Areas where agents (people, pallets) may be placed.
    pub spawn_areas: Vec<Region>,
    /// Named points.
    pub waypoints: Vec<Waypoint>,
    /// Named robot poses.
    pub robot_mounts: Vec<RobotMount>,
    /// Named sensor placements on the robot.
    pub sensor_mounts: Vec<SensorMount>,
}

impl Scene {
    /// One of the scenes compiled into the binary (see [`Scene::builtin_names`]).
    pub fn builtin(name: &str) -> Result<Scene, SceneError> {
        let (_, src) =
            BUILTIN.iter().find(|(n, _)| *n == name).ok_or_else(|| SceneError::UnknownBuiltin {
                name: name.to_string(),
                available: BUILTIN_NAMES.join(", "),
            })?;
        Self::from_toml_str(src, &format!("scenes/{name}.toml"))
    }

    /// The names [`Scene::builtin`] accepts.
    pub fn builtin_names() -> &'static [&'static str] {
        BUILTIN_NAMES
    }

    /// Loads and validates a scene file.
    pub fn from_path(path: &Path) -> Result<Scene, SceneError> {
        let origin = path.display().to_string();
        let src = std::fs::read_to_string(path)
            .map_err(|source| SceneError::Io { path: origin.clone(), source })?;
        Self::from_toml_str(&src, &origin)
    }

    /// A builtin name, or else a path to a scene file.
    pub fn from_name_or_path(name_or_path: &str) -> Result<Scene, SceneError> {
        if BUILTIN_NAMES.contains(&name_or_path) {
            Self::builtin(name_or_path)
        } else if name_or_path.ends_with(".toml") || Path::new(name_or_path).exists() {
            Self::from_path(Path::new(name_or_path))
        } else {
            Self::builtin(name_or_path)
        }
    }

    /// Parses and validates TOML source; `origin` labels errors (usually the file name).
    pub fn from_toml_str(src: &str, origin: &str) -> Result<Scene, SceneError> {
        let file: spec::SceneFile = toml::from_str(src).map_err(|e| SceneError::Toml {
            origin: origin.to_string(),
            location: e.span().map(|s| LineCol::at(src, s.start)),
            message: e.message().trim().to_string(),
        })?;
        validate::validate(file, origin, src)
    }

    /// The material called `name`.
    pub fn material_id(&self, name: &str) -> Option<MaterialId> {
        self.materials.iter().position(|m| m.name == name).map(|i| i as MaterialId)
    }

    /// The robot mount called `name`.
    pub fn robot_mount(&self, name: &str) -> Option<&RobotMount> {
        self.robot_mounts.iter().find(|m| m.name == name)
    }

    /// The sensor mount called `name`.
    pub fn sensor_mount(&self, name: &str) -> Option<&SensorMount> {
        self.sensor_mounts.iter().find(|m| m.name == name)
    }

    /// The waypoint called `name`.
    pub fn waypoint(&self, name: &str) -> Option<&Waypoint> {
        self.waypoints.iter().find(|w| w.name == name)
    }

    /// The room called `name`.
    pub fn room(&self, name: &str) -> Option<&Region> {
        self.rooms.iter().find(|r| r.name == name)
    }

    /// The spawn area called `name`.
    pub fn spawn_area(&self, name: &str) -> Option<&Region> {
        self.spawn_areas.iter().find(|r| r.name == name)
    }

    /// The shape called `name`.
    pub fn shape(&self, name: &str) -> Option<&SceneShape> {
        self.shapes.iter().find(|s| s.name.as_deref() == Some(name))
    }
}

#[cfg(test)]
mod tests;
