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
///
/// Immutable once built, and every table gets its own [`BeamTable::id`] (clones keep it), so a
/// caster can recognise the table of its last scan without comparing 2 × beams floats.
#[derive(Debug, Clone)]
pub struct BeamTable {
    angles_rad: Vec<f64>,
    cos: Vec<f64>,
    sin: Vec<f64>,
    id: u64,
}

/// Two tables are equal when their beams are (whatever their ids).
impl PartialEq for BeamTable {
    fn eq(&self, other: &Self) -> bool {
        self.angles_rad == other.angles_rad && self.cos == other.cos && self.sin == other.sin
    }
}

impl BeamTable {
    /// `count` beams starting at `angle_min_rad`, `increment_rad` apart.
    pub fn new(angle_min_rad: f64, increment_rad: f64, count: usize) -> Self {
        let angles_rad: Vec<f64> =
            (0..count).map(|i| angle_min_rad + increment_rad * i as f64).collect();
        Self::from_angles(angles_rad)
    }

    /// Beams at the given angles (any order or spacing; casters handle irregular tables).
    pub fn from_angles(angles_rad: Vec<f64>) -> Self {
        let cos = angles_rad.iter().map(|a| a.cos()).collect();
        let sin = angles_rad.iter().map(|a| a.sin()).collect();
        Self::from_parts(angles_rad, cos, sin)
    }

    /// A table from its three arrays as given (directions need not be unit length or finite:
    /// a beam without a finite direction never hits). The lengths must agree.
    ///
    /// # Panics
    /// When the three lengths differ.
    pub fn from_parts(angles_rad: Vec<f64>, cos: Vec<f64>, sin: Vec<f64>) -> Self {
        use std::sync::atomic::{AtomicU64, Ordering};
        static NEXT_ID: AtomicU64 = AtomicU64::new(0);
        assert!(
            angles_rad.len() == cos.len() && cos.len() == sin.len(),
            "beam table arrays differ in length: {} angles, {} cos, {} sin",
            angles_rad.len(),
            cos.len(),
            sin.len()
        );
        Self { angles_rad, cos, sin, id: NEXT_ID.fetch_add(1, Ordering::Relaxed) }
    }

    /// Beam angles, radians, in the sensor frame.
    pub fn angles_rad(&self) -> &[f64] {
        &self.angles_rad
    }
    /// `cos` of each angle.
    pub fn cos(&self) -> &[f64] {
        &self.cos
    }
    /// `sin` of each angle.
    pub fn sin(&self) -> &[f64] {
        &self.sin
    }
    /// This table's identity: unique per table built, shared by its clones.
    pub fn id(&self) -> u64 {
        self.id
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
///
/// `repr(C)`, so that the fast caster can write one in three 8-byte stores instead of five
/// (the layout is asserted below).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct CastHit {
    /// Distance from the sensor origin, metres; `f64::INFINITY` when nothing is within range.
    pub range_m: f64,
    /// What was hit ([`HitKind::Nothing`] for no hit).
    pub label: HitKind,
    /// `|cos|` of the angle between the beam and the surface normal (1 = head-on, 0 = grazing);
    /// 0 for no hit.
    pub incidence_cos: f32,
    /// Material of the surface hit (meaningless for no hit).
    pub material: MaterialId,
}

// The layout `fast::zbuffer::HitWords` writes: range, label, incidence, material, padding.
const _: () = {
    assert!(std::mem::size_of::<CastHit>() == 24 && std::mem::align_of::<CastHit>() == 8);
    assert!(std::mem::offset_of!(CastHit, range_m) == 0);
    assert!(std::mem::offset_of!(CastHit, label) == 8 && std::mem::size_of::<HitKind>() == 8);
    assert!(std::mem::offset_of!(CastHit, incidence_cos) == 16);
    assert!(std::mem::offset_of!(CastHit, material) == 20);
};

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

#[cfg(test)]
mod tests {
    use super::BeamTable;

    #[test]
    fn tables_have_their_own_ids_and_compare_by_beams() {
        let a = BeamTable::new(-1.0, 0.25, 9);
        let b = BeamTable::new(-1.0, 0.25, 9);
        assert_ne!(a.id(), b.id(), "two tables built separately share an id");
        assert_eq!(a, b, "equal beams compare equal whatever the ids");
        assert_eq!(a.clone().id(), a.id());
        assert_ne!(a, BeamTable::new(-1.0, 0.25, 8));
        let c = BeamTable::from_angles(a.angles_rad().to_vec());
        assert_eq!(c, a);
        assert_eq!((c.len(), c.cos()[4], c.sin()[4]), (9, 0.0f64.cos(), 0.0));
    }

    #[test]
    #[should_panic(expected = "differ in length")]
    fn mismatched_arrays_are_refused() {
        BeamTable::from_parts(vec![0.0, 1.0], vec![1.0], vec![0.0, 1.0]);
    }
}
