//! Drawing free start spots for people at random in an area.

use super::derive_seed;
use crate::plane::PlanarScene;
use crate::scene::polygon;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use scanbench_types::{Point2, Pose2};
use std::f64::consts::TAU;

/// Clearance of a person's centre from obstacles, metres (legs sit ±0.125 m off the centre).
pub const OBSTACLE_CLEARANCE_M: f64 = 0.35;
/// Smallest distance between two people's centres, metres.
pub const PERSON_SPACING_M: f64 = 0.7;
/// Smallest distance of a person from the robot's centre, metres.
pub const ROBOT_CLEARANCE_M: f64 = 0.8;

/// Distance from `p` to the nearest obstacle of `scene`.
pub fn obstacle_distance_m(scene: &PlanarScene, p: Point2) -> f64 {
    let seg = scene.segments.iter().map(|s| {
        let e = s.b - s.a;
        let len2 = e.dot(e);
        let t = if len2 > 0.0 { ((p - s.a).dot(e) / len2).clamp(0.0, 1.0) } else { 0.0 };
        p.dist(s.a + e * t)
    });
    let disc = scene.discs.iter().map(|d| (p.dist(d.center) - d.radius_m).max(0.0));
    seg.chain(disc).fold(f64::INFINITY, f64::min)
}

/// Whole placements tried before giving up: one person at a time is greedy, so a crowded room
/// can fail with one draw order and succeed with another.
const PLACEMENT_ATTEMPTS: u64 = 16;

/// `count` poses inside `area`, clear of obstacles, of `taken` spots, of each other and of the
/// robot, with random facings; `None` when no placement is found ([`PLACEMENT_ATTEMPTS`]
/// placements from seeds derived from `seed`, the first from `seed` itself, each with 200
/// draws per person).
pub fn free_spots(
    area: &[Point2],
    obstacles: &PlanarScene,
    taken: &[Point2],
    robot: Point2,
    count: usize,
    seed: u64,
) -> Option<Vec<Pose2>> {
    (0..PLACEMENT_ATTEMPTS).find_map(|attempt| {
        let seed = if attempt == 0 { seed } else { derive_seed(seed, attempt) };
        place_once(area, obstacles, taken, robot, count, seed)
    })
}

fn place_once(
    area: &[Point2],
    obstacles: &PlanarScene,
    taken: &[Point2],
    robot: Point2,
    count: usize,
    seed: u64,
) -> Option<Vec<Pose2>> {
    let mut rng = StdRng::seed_from_u64(seed);
    let (lo, hi) = area.iter().fold(
        (
            Point2::new(f64::INFINITY, f64::INFINITY),
            Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        ),
        |(lo, hi), p| {
            (Point2::new(lo.x.min(p.x), lo.y.min(p.y)), Point2::new(hi.x.max(p.x), hi.y.max(p.y)))
        },
    );
    if !(lo.is_finite() && hi.is_finite() && lo.x < hi.x && lo.y < hi.y) {
        return None;
    }
    let mut placed: Vec<Point2> = taken.to_vec();
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        let spot = (0..200).find_map(|_| {
            let p = Point2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
            let ok = polygon::contains(area, p)
                && obstacle_distance_m(obstacles, p) > OBSTACLE_CLEARANCE_M
                && p.dist(robot) > ROBOT_CLEARANCE_M
                && placed.iter().all(|q| q.dist(p) > PERSON_SPACING_M);
            ok.then_some(p)
        })?;
        placed.push(spot);
        out.push(Pose2::new(spot.x, spot.y, rng.random_range(0.0..TAU)));
    }
    Some(out)
}
