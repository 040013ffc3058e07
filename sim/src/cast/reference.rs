//! The exact f64 reference caster: every beam against every primitive, nearest hit wins.
//!
//! [`ReferenceCaster`] is the ground truth the other casters are measured against. It is brute
//! force (O(beams × primitives)) and makes no assumption about the scene beyond what
//! [`PlanarScene`] documents, so it is slow but easy to check by hand.
//!
//! Semantics (the fast caster follows them, up to ties):
//! - A beam hits a segment where the ray meets it at a distance `t` with `0 < t <= max_range_m`,
//!   endpoints included (with [`ENDPOINT_SLACK`], so no beam slips through a shared corner).
//!   Facing is ignored: the nearest crossing wins. From outside a closed CCW shape a front face
//!   is always nearer than any back face, so this is the same as culling back faces; a ray
//!   starting *inside* a closed shape reports the first edge it crosses on the way out (outlines
//!   are hollow: a sensor inside a box sees the box's inner walls, not range 0).
//! - A ray parallel to a segment (including a segment pointing straight at the sensor) does not
//!   hit it; in a closed outline the neighbouring edges cover that direction.
//! - Discs are solid outlines: a beam hits at the near crossing of the circle; a tangent beam
//!   (perpendicular offset equal to the radius) hits at the tangent point; from inside a disc the
//!   beam reports the far crossing.
//! - Degenerate input never panics: zero-length or non-finite segments, discs with a radius that
//!   is not positive and finite, and non-finite poses, directions or ranges yield no hit.
//! - Exact ties (two primitives at the same distance) go to the lower primitive index, segments
//!   before discs.
//!
//! ```
//! use scanbench_sim::cast::reference::ReferenceCaster;
//! use scanbench_sim::plane::{PlanarScene, Segment};
//! use scanbench_types::{HitKind, Point2};
//! let wall = Segment {
//!     a: Point2::new(3.0, -1.0),
//!     b: Point2::new(3.0, 1.0),
//!     two_sided: true,
//!     label: HitKind::Wall,
//!     material: 0,
//! };
//! let caster = ReferenceCaster::new(&PlanarScene { segments: vec![wall], discs: vec![] });
//! let hit = caster.cast_ray(Point2::new(0.0, 0.0), Point2::new(1.0, 0.0), 10.0);
//! assert_eq!(hit.range_m, 3.0);
//! assert_eq!(hit.label, HitKind::Wall);
//! ```

use super::{BeamTable, CastHit, Caster};
use crate::plane::{Disc, PlanarScene, Segment};
use scanbench_types::{Point2, Pose2};

/// Which primitive of a [`PlanarScene`] a candidate hit lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Primitive {
    /// Index into [`PlanarScene::segments`].
    Segment(usize),
    /// Index into [`PlanarScene::discs`].
    Disc(usize),
}

/// One crossing of a ray with one primitive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// The hit as it would be reported if this primitive were the nearest.
    pub hit: CastHit,
    /// The primitive crossed.
    pub primitive: Primitive,
}

/// Brute-force exact f64 caster; see the [module docs](self).
#[derive(Debug, Clone, Default)]
pub struct ReferenceCaster {
    scene: PlanarScene,
}

impl ReferenceCaster {
    /// A caster over a copy of `scene`.
    pub fn new(scene: &PlanarScene) -> Self {
        Self { scene: scene.clone() }
    }

    /// Replaces the scene (reusing the allocations).
    pub fn set_scene(&mut self, scene: &PlanarScene) {
        self.scene.segments.clone_from(&scene.segments);
        self.scene.discs.clone_from(&scene.discs);
    }

    /// The scene cast against.
    pub fn scene(&self) -> &PlanarScene {
        &self.scene
    }

    /// The first hit of the ray from `origin_in_world` along `dir_in_world` (any non-zero
    /// length) within `max_range_m`.
    pub fn cast_ray(
        &self,
        origin_in_world: Point2,
        dir_in_world: Point2,
        max_range_m: f64,
    ) -> CastHit {
        let Some(dir) = unit(dir_in_world) else { return CastHit::NONE };
        if !origin_in_world.is_finite() || max_range_m.is_nan() {
            return CastHit::NONE;
        }
        let mut best = CastHit::NONE;
        for (seg, _) in self.segment_hits(origin_in_world, dir, max_range_m) {
            if seg.range_m < best.range_m {
                best = seg;
            }
        }
        for (disc, _) in self.disc_hits(origin_in_world, dir, max_range_m) {
            if disc.range_m < best.range_m {
                best = disc;
            }
        }
        best
    }

    /// Every crossing of the ray within `max_range_m`, nearest first (ties by primitive), into
    /// `out` (cleared first). `out[0]` is what [`cast_ray`](Self::cast_ray) reports; the gap to
    /// `out[1]` tells how close a beam is to a tie.
    pub fn ray_candidates(
        &self,
        origin_in_world: Point2,
        dir_in_world: Point2,
        max_range_m: f64,
        out: &mut Vec<Candidate>,
    ) {
        out.clear();
        let Some(dir) = unit(dir_in_world) else { return };
        if !origin_in_world.is_finite() || max_range_m.is_nan() {
            return;
        }
        out.extend(
            self.segment_hits(origin_in_world, dir, max_range_m)
                .map(|(hit, i)| Candidate { hit, primitive: Primitive::Segment(i) }),
        );
        out.extend(
            self.disc_hits(origin_in_world, dir, max_range_m)
                .map(|(hit, i)| Candidate { hit, primitive: Primitive::Disc(i) }),
        );
        out.sort_by(|p, q| {
            p.hit.range_m.total_cmp(&q.hit.range_m).then(p.primitive.cmp(&q.primitive))
        });
    }

    fn segment_hits(
        &self,
        origin: Point2,
        dir: Point2,
        max_range_m: f64,
    ) -> impl Iterator<Item = (CastHit, usize)> + '_ {
        self.scene.segments.iter().enumerate().filter_map(move |(i, seg)| {
            let (range_m, incidence_cos) = ray_segment(origin, dir, seg)?;
            (range_m <= max_range_m).then_some((
                CastHit {
                    range_m,
                    label: seg.label,
                    material: seg.material,
                    incidence_cos: incidence_cos as f32,
                },
                i,
            ))
        })
    }

    fn disc_hits(
        &self,
        origin: Point2,
        dir: Point2,
        max_range_m: f64,
    ) -> impl Iterator<Item = (CastHit, usize)> + '_ {
        self.scene.discs.iter().enumerate().filter_map(move |(i, disc)| {
            let (range_m, incidence_cos) = ray_disc(origin, dir, disc)?;
            (range_m <= max_range_m).then_some((
                CastHit {
                    range_m,
                    label: disc.label,
                    material: disc.material,
                    incidence_cos: incidence_cos as f32,
                },
                i,
            ))
        })
    }
}

impl Caster for ReferenceCaster {
    fn cast_scan(
        &mut self,
        sensor_in_world: Pose2,
        beams: &BeamTable,
        max_range_m: f64,
        out: &mut Vec<CastHit>,
    ) {
        out.clear();
        let origin = sensor_in_world.translation();
        let (sin_yaw, cos_yaw) = sensor_in_world.yaw_rad.sin_cos();
        out.extend(beams.cos().iter().zip(beams.sin()).map(|(&c, &s)| {
            let dir = Point2::new(cos_yaw * c - sin_yaw * s, sin_yaw * c + cos_yaw * s);
            self.cast_ray(origin, dir, max_range_m)
        }));
    }
}

/// `dir` scaled to unit length, or `None` if it is zero or not finite.
fn unit(dir: Point2) -> Option<Point2> {
    let norm = dir.norm();
    (norm > 0.0 && norm.is_finite()).then(|| dir * (1.0 / norm))
}

/// Segments are extended by this fraction of their length at both ends, so that rounding never
/// lets a beam through the corner shared by two edges (1e-12 of a 10 m edge is 1e-11 m).
pub const ENDPOINT_SLACK: f64 = 1e-12;

/// Distance along the unit ray `origin + t·dir` to `seg` (`t > 0`, endpoints included) and
/// `|cos|` of the incidence angle, or `None` (parallel, degenerate or behind).
pub fn ray_segment(origin: Point2, dir: Point2, seg: &Segment) -> Option<(f64, f64)> {
    let edge = seg.b - seg.a;
    let den = dir.cross(edge);
    let len = edge.norm();
    if den == 0.0 || !den.is_finite() || len.is_nan() || len <= 0.0 {
        return None;
    }
    let w = seg.a - origin;
    let t = w.cross(edge) / den;
    let u = w.cross(dir) / den;
    (t > 0.0 && (-ENDPOINT_SLACK..=1.0 + ENDPOINT_SLACK).contains(&u))
        .then(|| (t, (den / len).abs().min(1.0)))
}

/// Distance along the unit ray `origin + t·dir` to the circle of `disc` (near crossing, or far
/// crossing from inside) and `|cos|` of the incidence angle, or `None`.
pub fn ray_disc(origin: Point2, dir: Point2, disc: &Disc) -> Option<(f64, f64)> {
    let r = disc.radius_m;
    if !(r > 0.0 && r.is_finite()) {
        return None;
    }
    let w = disc.center - origin;
    let proj = w.dot(dir);
    let perp = dir.cross(w).abs();
    let h2 = (r - perp) * (r + perp);
    if h2.is_nan() || h2 < 0.0 {
        return None;
    }
    let h = h2.sqrt();
    let near = proj - h;
    let t = if near > 0.0 { near } else { proj + h };
    (t > 0.0 && t.is_finite()).then(|| (t, (h / r).min(1.0)))
}
