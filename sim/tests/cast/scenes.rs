//! Hand-built planar scenes, sensor presets and the beam-by-beam comparison with its tie rules.

use scanbench_sim::cast::reference::{Candidate, Primitive, ReferenceCaster};
use scanbench_sim::cast::{BeamTable, CastHit, Caster};
use scanbench_sim::plane::{Disc, PlanarScene, Segment};
use scanbench_types::{HitKind, Point2, Pose2};
use std::f64::consts::{PI, TAU};

/// Two reference candidates of different primitives this close are an exact tie (metres).
pub const TIE_RANGE_M: f64 = 1e-9;
/// A beam passing this close to a segment endpoint or a disc's silhouette goes through a
/// silhouette corner (metres; f32 sensor-frame vertices are good to about 1e-6 m at 10 m).
pub const TIE_CORNER_M: f64 = 1e-5;
/// A first surface within this fraction of the maximum range is a tie with "no return".
pub const TIE_MAX_RANGE_REL: f64 = 1e-4;

/// A one-sided segment (edge of a closed CCW shape).
pub fn edge(a: Point2, b: Point2, label: HitKind) -> Segment {
    Segment { a, b, two_sided: false, label, material: 1 }
}

/// A closed CCW polygon as one-sided edges.
pub fn polygon(vertices: &[Point2], label: HitKind) -> Vec<Segment> {
    (0..vertices.len())
        .map(|i| edge(vertices[i], vertices[(i + 1) % vertices.len()], label))
        .collect()
}

/// A `2·half_x × 2·half_y` rectangle centred at `center`, rotated by `yaw_rad`.
pub fn rect(
    center: Point2,
    half_x: f64,
    half_y: f64,
    yaw_rad: f64,
    label: HitKind,
) -> Vec<Segment> {
    let pose = Pose2::new(center.x, center.y, yaw_rad);
    let corners = [(-half_x, -half_y), (half_x, -half_y), (half_x, half_y), (-half_x, half_y)];
    let v: Vec<Point2> =
        corners.iter().map(|&(x, y)| pose.transform_point(Point2::new(x, y))).collect();
    polygon(&v, label)
}

/// An open chain of two-sided segments.
pub fn polyline(points: &[Point2], label: HitKind) -> Vec<Segment> {
    points
        .windows(2)
        .map(|w| Segment { a: w[0], b: w[1], two_sided: true, label, material: 2 })
        .collect()
}

/// A disc.
pub fn disc(center: Point2, radius_m: f64, label: HitKind) -> Disc {
    Disc { center, radius_m, label, material: 3 }
}

/// Beam tables of the sensor presets (URG-04LX, SICK S3000, UTM-30LX) and a 360° scanner.
pub fn preset_beams(which: usize) -> BeamTable {
    match which % 4 {
        0 => BeamTable::new(-2.086_214_86, TAU / 1024.0, 682),
        1 => BeamTable::new(-95f64.to_radians(), 0.25f64.to_radians(), 761),
        2 => BeamTable::new(-135f64.to_radians(), 0.25f64.to_radians(), 1081),
        _ => BeamTable::new(-PI, TAU / 720.0, 720),
    }
}

/// Unit beam direction of beam `i` in the world frame.
pub fn beam_dir(pose: Pose2, beams: &BeamTable, i: usize) -> Point2 {
    Point2::new(beams.cos()[i], beams.sin()[i]).rotated(pose.yaw_rad)
}

/// Smallest distance from the ray to a silhouette feature within `max_range_m`: a segment
/// endpoint in front of the sensor, or the circle of a disc where the ray is tangent.
pub fn silhouette_clearance_m(
    scene: &PlanarScene,
    origin: Point2,
    dir: Point2,
    max_range_m: f64,
) -> f64 {
    let endpoints = scene.segments.iter().flat_map(|s| [s.a, s.b]).filter_map(|p| {
        let w = p - origin;
        (w.dot(dir) > 0.0 && w.norm() <= max_range_m * (1.0 + TIE_MAX_RANGE_REL) + TIE_CORNER_M)
            .then(|| dir.cross(w).abs())
    });
    let tangents = scene.discs.iter().filter_map(|d| {
        let w = d.center - origin;
        (w.dot(dir) > -d.radius_m).then(|| (dir.cross(w).abs() - d.radius_m).abs())
    });
    endpoints.chain(tangents).fold(f64::INFINITY, f64::min)
}

/// How two casters compare on one scan.
#[derive(Debug, Default)]
pub struct Comparison {
    /// Beams compared.
    pub beams: usize,
    /// Beams that differ at a tie (allowed).
    pub ties: usize,
    /// Beams that agree only within the f32 rounding bound (see [`Tolerance`]).
    pub ill_conditioned: usize,
    /// Largest range difference over agreeing beams, metres.
    pub worst_m: f64,
    /// Beams that differ without a tie.
    pub failures: Vec<String>,
}

/// How far two casters may differ on an agreeing beam.
#[derive(Debug, Clone, Copy)]
pub struct Tolerance {
    /// Range difference allowed, metres.
    pub range_m: f64,
    /// For a caster that intersects in f32 (rapier): the relative rounding `k` of its
    /// ill-conditioned formulas. Beyond `range_m`, a range difference up to `k·t / cos²` on a
    /// segment (line-line parameters from dot products) or `k·t² / (r·cos)` on a disc (the
    /// quadratic's discriminant) is rounding, not a wrong hit; the label must still agree.
    /// 0 for none.
    pub f32_conditioning: f64,
    /// Incidence-cosine difference allowed on well-conditioned beams.
    pub incidence: f32,
}

impl Tolerance {
    /// The fast caster against the reference: 1e-5 m at any incidence.
    pub const FAST: Self = Self { range_m: 1e-5, f32_conditioning: 0.0, incidence: 1e-4 };
}

/// Whether `o` agrees with `r` (`r` from the more exact caster) to `range_tol_m`.
fn agree(r: &CastHit, o: &CastHit, range_tol_m: f64, incidence_tol: f32) -> bool {
    if r.range_m.is_infinite() || o.range_m.is_infinite() {
        return r.range_m == o.range_m && r.label == o.label;
    }
    (r.range_m - o.range_m).abs() <= range_tol_m
        && r.label == o.label
        && r.material == o.material
        && (r.incidence_cos - o.incidence_cos).abs() <= incidence_tol
}

/// The f32 rounding bound of [`Tolerance::f32_conditioning`] for the reference's winner.
fn conditioning_bound_m(scene: &PlanarScene, winner: &Candidate, k: f64) -> f64 {
    let (t, cos) = (winner.hit.range_m, f64::from(winner.hit.incidence_cos).max(1e-6));
    match winner.primitive {
        Primitive::Segment(_) => k * t / (cos * cos),
        Primitive::Disc(i) => k * t * t / (scene.discs[i].radius_m * cos),
    }
}

/// Compares `other` (one scan from `pose`) with the reference beam by beam.
pub fn compare(
    reference: &ReferenceCaster,
    pose: Pose2,
    beams: &BeamTable,
    max_range_m: f64,
    other: &[CastHit],
    tol: Tolerance,
) -> Comparison {
    let mut exact = Vec::new();
    reference.clone().cast_scan(pose, beams, max_range_m, &mut exact);
    compare_pair(reference, pose, beams, max_range_m, [&exact, other], tol)
}

/// Compares two scans from `pose` beam by beam (`one` from the more exact caster); where they
/// differ, the reference decides whether the beam is a tie.
pub fn compare_pair(
    reference: &ReferenceCaster,
    pose: Pose2,
    beams: &BeamTable,
    max_range_m: f64,
    [one, other]: [&[CastHit]; 2],
    tol: Tolerance,
) -> Comparison {
    let mut cmp = Comparison { beams: beams.len(), ..Comparison::default() };
    assert_eq!((one.len(), other.len()), (beams.len(), beams.len()), "one hit per beam");
    let origin = pose.translation();
    let mut cands: Vec<Candidate> = Vec::new();
    for (i, (r, o)) in one.iter().zip(other).enumerate() {
        if agree(r, o, tol.range_m, tol.incidence) {
            if r.range_m.is_finite() {
                cmp.worst_m = cmp.worst_m.max((r.range_m - o.range_m).abs());
            }
            continue;
        }
        let dir = beam_dir(pose, beams, i);
        reference.ray_candidates(origin, dir, f64::INFINITY, &mut cands);
        if let Some(winner) = cands.first().filter(|_| tol.f32_conditioning > 0.0) {
            let bound_m = conditioning_bound_m(reference.scene(), winner, tol.f32_conditioning);
            if agree(r, o, tol.range_m + bound_m, 1.0) {
                cmp.ill_conditioned += 1;
                continue;
            }
        }
        let exact_tie = cands.len() >= 2
            && cands[0].primitive != cands[1].primitive
            && cands[1].hit.range_m - cands[0].hit.range_m <= TIE_RANGE_M;
        let corner =
            silhouette_clearance_m(reference.scene(), origin, dir, max_range_m) <= TIE_CORNER_M;
        let at_max = cands.first().is_some_and(|c| {
            (c.hit.range_m - max_range_m).abs() <= TIE_MAX_RANGE_REL * max_range_m
        });
        if exact_tie || corner || at_max {
            cmp.ties += 1;
        } else {
            cmp.failures.push(format!(
                "beam {i}: {r:?} vs {o:?}; reference candidates {:?}",
                &cands[..cands.len().min(3)]
            ));
        }
    }
    cmp
}
