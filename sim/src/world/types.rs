//! Public value types of the world: mover ids and parts, collider bookkeeping, errors.

use crate::plane::MaterialId;
use scanbench_types::{HitKind, Point2};

/// Handle of a mover returned by [`World::add_disc`](super::World::add_disc) and friends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MoverId(pub u32);

/// Why a world could not be built or changed.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// A mover or static primitive has impossible geometry.
    #[error("{what}: field `{field}`: {reason}")]
    InvalidGeometry {
        /// What was being added (`mover "left leg 3"`, `shapes[4]`).
        what: String,
        /// Which parameter.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The id names no live mover.
    #[error("no mover with id {0:?}")]
    UnknownMover(MoverId),
}

/// One part of a mover, in the mover's body frame.
#[derive(Debug, Clone, PartialEq)]
pub enum PartShape {
    /// A disc.
    Disc {
        /// Centre in the body frame, metres.
        center_in_body: Point2,
        /// Radius, metres.
        radius_m: f64,
    },
    /// A simple polygon (either winding; stored counter-clockwise).
    Polygon {
        /// Vertices in the body frame, metres.
        vertices_in_body: Vec<Point2>,
    },
}

/// A part with its vertical extent.
#[derive(Debug, Clone, PartialEq)]
pub struct MoverPart {
    /// Outline.
    pub shape: PartShape,
    /// Bottom, metres above the floor.
    pub z_min_m: f64,
    /// Top, metres above the floor.
    pub z_max_m: f64,
}

/// Where a collider came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColliderSource {
    /// `scene.shapes[shape]` (or primitive `shape` of [`World::from_planar`](super::World::from_planar)).
    Static {
        /// Index of the shape.
        shape: usize,
    },
    /// Part `part` of a mover.
    Mover {
        /// The mover.
        mover: MoverId,
        /// Index into its parts.
        part: usize,
    },
}

/// What a collider's `user_data` points at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColliderInfo {
    /// Origin of the collider.
    pub source: ColliderSource,
    /// What a beam hitting it reports.
    pub label: HitKind,
    /// Material id.
    pub material: MaterialId,
    /// Bottom of the vertical extent, metres.
    pub z_min_m: f64,
    /// Top of the vertical extent, metres.
    pub z_max_m: f64,
}

impl ColliderInfo {
    /// Whether a scan plane at `height_m` cuts it.
    pub fn visible_at(&self, height_m: f64) -> bool {
        self.z_min_m <= height_m && height_m <= self.z_max_m
    }
}
