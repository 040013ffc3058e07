//! The validated, resolved form of a scene: what the world and the agents consume.

use crate::plane::MaterialId;
use scanbench_types::{HitKind, Point2, Pose2};
use serde::Serialize;

/// An axis-aligned rectangle, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bounds {
    /// Lower-left corner.
    pub min: Point2,
    /// Upper-right corner.
    pub max: Point2,
}

impl Bounds {
    /// Whether `p` is inside or on the border (with `tolerance_m` slack).
    pub fn contains(&self, p: Point2, tolerance_m: f64) -> bool {
        p.x >= self.min.x - tolerance_m
            && p.x <= self.max.x + tolerance_m
            && p.y >= self.min.y - tolerance_m
            && p.y <= self.max.y + tolerance_m
    }
    /// Width (x) and height (y), metres.
    pub fn size(&self) -> (f64, f64) {
        (self.max.x - self.min.x, self.max.y - self.min.y)
    }
}

/// How a surface answers a LIDAR beam.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Material {
    /// Unique name within the scene.
    pub name: String,
    /// Diffuse reflectivity, 0 (black) .. 1 (white); drives intensities and dark-surface
    /// dropouts at long range.
    pub reflectivity: f64,
    /// Dropout probability of a head-on return, 0..1.
    pub dropout_base: f64,
    /// Extra dropout probability at grazing incidence, 0..1.
    pub dropout_grazing: f64,
    /// Exponent `k` of the grazing term (see [`Material::dropout_probability`]).
    pub dropout_grazing_exponent: f64,
}

impl Material {
    /// A neutral material (reflectivity 0.5, 0.1 % head-on dropouts, 20 % extra at grazing).
    pub fn neutral(name: &str) -> Self {
        Self {
            name: name.to_string(),
            reflectivity: 0.5,
            dropout_base: 0.001,
            dropout_grazing: 0.2,
            dropout_grazing_exponent: 4.0,
        }
    }

    /// Probability that a return from this surface is lost, for a beam whose direction makes an
    /// angle θ with the surface normal (`incidence_cos = |cos θ|`):
    /// `base + grazing · (1 - |cos θ|)^k`, clamped to 0..1.
    pub fn dropout_probability(&self, incidence_cos: f64) -> f64 {
        let grazing = (1.0 - incidence_cos.clamp(0.0, 1.0)).powf(self.dropout_grazing_exponent);
        (self.dropout_base + self.dropout_grazing * grazing).clamp(0.0, 1.0)
    }
}

/// The outline of a static shape in the world frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Geometry {
    /// A rectangle of `size_x_m × size_y_m` (before the yaw) centred at `center`.
    Box {
        /// Centre, metres.
        center: Point2,
        /// Side along the box's own x axis, metres.
        size_x_m: f64,
        /// Side along the box's own y axis, metres.
        size_y_m: f64,
        /// Rotation, radians, counter-clockwise.
        yaw_rad: f64,
    },
    /// A simple polygon, vertices counter-clockwise (normalised on load).
    Polygon {
        /// Vertices, metres.
        vertices: Vec<Point2>,
    },
    /// An open chain of two-sided segments.
    Polyline {
        /// Points, metres.
        points: Vec<Point2>,
    },
    /// A circle.
    Circle {
        /// Centre, metres.
        center: Point2,
        /// Radius, metres.
        radius_m: f64,
    },
}

impl Geometry {
    /// The vertices of the outline (box corners CCW, polygon, polyline points; the centre of a
    /// circle).
    pub fn outline(&self) -> Vec<Point2> {
        match self {
            Geometry::Box { center, size_x_m, size_y_m, yaw_rad } => {
                super::polygon::box_corners(*center, *size_x_m, *size_y_m, *yaw_rad).to_vec()
            }
            Geometry::Polygon { vertices } => vertices.clone(),
            Geometry::Polyline { points } => points.clone(),
            Geometry::Circle { center, .. } => vec![*center],
        }
    }
}

/// A static shape of the scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneShape {
    /// Optional unique name (`"sofa"`).
    pub name: Option<String>,
    /// What a beam hitting it reports.
    pub label: HitKind,
    /// Index into [`super::Scene::materials`].
    pub material: MaterialId,
    /// Bottom of its vertical extent, metres above the floor.
    pub z_min_m: f64,
    /// Top of its vertical extent, metres above the floor.
    pub z_max_m: f64,
    /// Outline.
    pub geometry: Geometry,
}

impl SceneShape {
    /// Whether a scan plane at `height_m` cuts this shape (`z_min_m <= height_m <= z_max_m`).
    pub fn visible_at(&self, height_m: f64) -> bool {
        self.z_min_m <= height_m && height_m <= self.z_max_m
    }
}

/// A named polygonal region: a room, or an area where agents may spawn.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Region {
    /// Unique name within its table.
    pub name: String,
    /// For spawn areas, the room they lie in.
    pub room: Option<String>,
    /// Outline, counter-clockwise, metres.
    pub polygon: Vec<Point2>,
}

impl Region {
    /// Whether `p` lies inside.
    pub fn contains(&self, p: Point2) -> bool {
        super::polygon::contains(&self.polygon, p)
    }
}

/// A named point agents can walk to or stand at.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Waypoint {
    /// Unique name.
    pub name: String,
    /// Room it lies in, if given.
    pub room: Option<String>,
    /// Position, metres.
    pub position: Point2,
}

/// A named pose where a robot can stand (`base_link` in the world).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotMount {
    /// Unique name.
    pub name: String,
    /// `base_link` in the world frame.
    pub pose_in_world: Pose2,
}

/// Where a sensor sits on the robot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorMount {
    /// Unique name.
    pub name: String,
    /// Sensor preset name (`urg-04lx`), if the mount is meant for one.
    pub sensor: Option<String>,
    /// Sensor frame in `base_link`.
    pub pose_in_base: Pose2,
    /// Scan plane height above the floor, metres.
    pub height_m: f64,
}
