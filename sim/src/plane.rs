//! A scene cut at one scan height: the planar primitives a ray caster sees.
//!
//! Every caster (rapier reference, f64 reference, fast whole-scan caster) consumes this one
//! representation, so they can be compared on exactly the same geometry.

use scanbench_types::{HitKind, Point2};

/// Index into a [`PlanarScene`]'s material table.
pub type MaterialId = u16;

/// A line segment of a scene's outline at the scan height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// First endpoint, world frame, metres.
    pub a: Point2,
    /// Second endpoint, world frame, metres.
    pub b: Point2,
    /// `false` for an edge of a closed shape wound counter-clockwise: its outward side is to the
    /// right of `a -> b`, and a ray arriving from the inside can never hit it first (casters may
    /// cull it as back-facing). `true` for polyline pieces, visible from both sides.
    pub two_sided: bool,
    /// What a beam hitting it reports.
    pub label: HitKind,
    /// Surface material.
    pub material: MaterialId,
}

/// A disc (a leg, a round table foot) at the scan height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre, world frame, metres.
    pub center: Point2,
    /// Radius, metres.
    pub radius_m: f64,
    /// What a beam hitting it reports.
    pub label: HitKind,
    /// Surface material.
    pub material: MaterialId,
}

/// The primitives visible at one scan height.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlanarScene {
    /// Segments (static outlines, pallet blocks, moving boxes).
    pub segments: Vec<Segment>,
    /// Discs (legs, round feet).
    pub discs: Vec<Disc>,
}
