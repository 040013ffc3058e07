//! The scene file format: serde structs mirroring the TOML one to one.
//!
//! Every table rejects unknown fields. Nothing here is validated beyond types; see
//! [`super::validate`] for the checks that turn a [`SceneFile`] into a [`super::Scene`].

use serde::Deserialize;
use toml::Spanned;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SceneFile {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// `[x_min, y_min, x_max, y_max]`, metres.
    pub bounds_m: [f64; 4],
    #[serde(default)]
    pub materials: Vec<Spanned<MaterialSpec>>,
    #[serde(default)]
    pub shapes: Vec<Spanned<ShapeSpec>>,
    #[serde(default)]
    pub rooms: Vec<Spanned<RegionSpec>>,
    #[serde(default)]
    pub spawn_areas: Vec<Spanned<RegionSpec>>,
    #[serde(default)]
    pub waypoints: Vec<Spanned<WaypointSpec>>,
    #[serde(default)]
    pub robot_mounts: Vec<Spanned<RobotMountSpec>>,
    #[serde(default)]
    pub sensor_mounts: Vec<Spanned<SensorMountSpec>>,
}

/// `[[materials]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MaterialSpec {
    pub name: String,
    pub reflectivity: f64,
    pub dropout_base: f64,
    #[serde(default)]
    pub dropout_grazing: f64,
    #[serde(default = "default_grazing_exponent")]
    pub dropout_grazing_exponent: f64,
}

fn default_grazing_exponent() -> f64 {
    4.0
}

/// What a shape is, for the per-beam label.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum KindSpec {
    Wall,
    Furniture,
    Object,
}

/// `[[shapes]]`, tagged by `type`.
#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub(crate) enum ShapeSpec {
    Box(BoxSpec),
    Polygon(PolygonSpec),
    Polyline(PolylineSpec),
    Circle(CircleSpec),
}

/// Fields every shape has, borrowed from whichever variant.
pub(crate) struct CommonView<'a> {
    pub name: Option<&'a str>,
    pub kind: KindSpec,
    pub object_id: Option<u32>,
    pub material: &'a str,
    pub z_min_m: f64,
    pub z_max_m: f64,
}

impl ShapeSpec {
    pub fn common(&self) -> CommonView<'_> {
        macro_rules! view {
            ($s:expr) => {
                CommonView {
                    name: $s.name.as_deref(),
                    kind: $s.kind,
                    object_id: $s.object_id,
                    material: &$s.material,
                    z_min_m: $s.z_min_m,
                    z_max_m: $s.z_max_m,
                }
            };
        }
        match self {
            ShapeSpec::Box(s) => view!(s),
            ShapeSpec::Polygon(s) => view!(s),
            ShapeSpec::Polyline(s) => view!(s),
            ShapeSpec::Circle(s) => view!(s),
        }
    }
}

/// `type = "box"`: a rectangle, `size_m = [along x, along y]` before the yaw.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BoxSpec {
    pub name: Option<String>,
    pub kind: KindSpec,
    pub object_id: Option<u32>,
    pub material: String,
    pub z_min_m: f64,
    pub z_max_m: f64,
    pub center_m: [f64; 2],
    pub size_m: [f64; 2],
    #[serde(default)]
    pub yaw_rad: f64,
}

/// `type = "polygon"`: a closed simple polygon, either winding.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PolygonSpec {
    pub name: Option<String>,
    pub kind: KindSpec,
    pub object_id: Option<u32>,
    pub material: String,
    pub z_min_m: f64,
    pub z_max_m: f64,
    pub vertices_m: Vec<[f64; 2]>,
}

/// `type = "polyline"`: an open chain of two-sided segments (a thin partition).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PolylineSpec {
    pub name: Option<String>,
    pub kind: KindSpec,
    pub object_id: Option<u32>,
    pub material: String,
    pub z_min_m: f64,
    pub z_max_m: f64,
    pub points_m: Vec<[f64; 2]>,
}

/// `type = "circle"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CircleSpec {
    pub name: Option<String>,
    pub kind: KindSpec,
    pub object_id: Option<u32>,
    pub material: String,
    pub z_min_m: f64,
    pub z_max_m: f64,
    pub center_m: [f64; 2],
    pub radius_m: f64,
}

/// `[[rooms]]` and `[[spawn_areas]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RegionSpec {
    pub name: String,
    /// For spawn areas: the room they belong to.
    pub room: Option<String>,
    pub polygon_m: Vec<[f64; 2]>,
}

/// `[[waypoints]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct WaypointSpec {
    pub name: String,
    pub room: Option<String>,
    pub position_m: [f64; 2],
}

/// `[[robot_mounts]]`: a named pose of `base_link` in the world.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RobotMountSpec {
    pub name: String,
    pub position_m: [f64; 2],
    #[serde(default)]
    pub yaw_rad: f64,
}

/// `[[sensor_mounts]]`: a sensor's pose in `base_link` and its height above the floor.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SensorMountSpec {
    pub name: String,
    pub sensor: Option<String>,
    pub position_m: [f64; 2],
    #[serde(default)]
    pub yaw_rad: f64,
    pub height_m: f64,
}
