//! Ray casting a whole scan against a [`PlanarScene`](crate::plane::PlanarScene).
//!
//! Every caster implements [`Caster`] over the same [`BeamTable`], so the reference casters and
//! the fast one are compared beam for beam on identical geometry.

pub mod fast;
pub mod rapier;
pub mod reference;

use crate::plane::MaterialId;
use scanbench_types::{HitKind, Pose2};

/// Beam directions of one sensor configuration, in the sensor frame, computed once.
#[derive(Debug, Clone, PartialEq)]
pub struct BeamTable {
    /// Beam angles, radians, increasing, in the sensor frame.
    pub angles_rad: Vec<f64>,
    /// `cos` of each angle.
    pub cos: Vec<f64>,
    /// `sin` of each angle.
    pub sin: Vec<f64>,
}

impl BeamTable {
    /// `count` beams starting at `angle_min_rad`, `increment_rad` apart.
    pub fn new(angle_min_rad: f64, increment_rad: f64, count: usize) -> Self {
        let angles_rad: Vec<f64> =
            (0..count).map(|i| angle_min_rad + increment_rad * i as f64).collect();
        let cos = angles_rad.iter().map(|a| a.cos()).collect();
        let sin = angles_rad.iter().map(|a| a.sin()).collect();
        Self { angles_rad, cos, sin }
    }
    /// Number of beams.
    pub fn len(&self) -> usize {
        self.angles_rad.len()
    }
    /// No beams.
    pub fn is_empty(&self) -> bool {
        self.angles_rad.is_empty()
    }
}

/// The exact first hit of one beam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CastHit {
    /// Distance from the sensor origin, metres; `f64::INFINITY` when nothing is within range.
    pub range_m: f64,
    /// What was hit ([`HitKind::Nothing`] for no hit).
    pub label: HitKind,
    /// Material of the surface hit (meaningless for no hit).
    pub material: MaterialId,
    /// `|cos|` of the angle between the beam and the surface normal (1 = head-on, 0 = grazing);
    /// 0 for no hit.
    pub incidence_cos: f32,
}

impl CastHit {
    /// No return within range.
    pub const NONE: Self =
        Self { range_m: f64::INFINITY, label: HitKind::Nothing, material: 0, incidence_cos: 0.0 };
}

/// Casts all beams of a scan at once.
pub trait Caster {
    /// Casts every beam of `beams` from `sensor_in_world`, writing the first hit within
    /// `max_range_m` of each into `out` (resized to `beams.len()`).
    fn cast_scan(
        &mut self,
        sensor_in_world: Pose2,
        beams: &BeamTable,
        max_range_m: f64,
        out: &mut Vec<CastHit>,
    );
}
