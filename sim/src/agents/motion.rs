//! How a person chooses where to go: stand, follow a route, or wander to random goals in a room.

use super::error::{AgentError, Result};
use super::geom::{point_in_polygon, polygon_area, polygon_boundary_distance, worst_obstacle};
use crate::plane::PlanarScene;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use scanbench_types::Point2;

/// A person's motion mode.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum Motion {
    /// Stands at the start pose for the whole run (feet planted, sway and weight shifts only);
    /// forces do not move a standing person.
    Standing,
    /// Walks through `points` in order, then stands at the last one (or starts over when
    /// `looped`).
    Waypoints {
        /// Route, world, metres.
        points: Vec<Point2>,
        /// Start over at the first point after the last.
        looped: bool,
    },
    /// Walks to goals drawn uniformly inside `room` (at least 0.4 m from its boundary and from
    /// obstacles), pausing at each for a time drawn from `[min_pause_s, max_pause_s]`.
    RandomGoals {
        /// Room polygon, world, metres (either winding).
        room: Vec<Point2>,
        /// Shortest pause at a goal, seconds.
        min_pause_s: f64,
        /// Longest pause at a goal, seconds.
        max_pause_s: f64,
    },
}

impl Motion {
    /// Checks the mode's data for person `person`.
    pub fn validate(&self, person: u32) -> Result<()> {
        let model = || format!("person {person}");
        match self {
            Motion::Standing => Ok(()),
            Motion::Waypoints { points, .. } => {
                if points.is_empty() {
                    return Err(AgentError::EmptyPath { model: model() });
                }
                match points.iter().find(|p| !p.is_finite()) {
                    Some(p) => Err(AgentError::InvalidParameter {
                        model: model(),
                        name: "waypoint",
                        value: if p.x.is_finite() { p.y } else { p.x },
                        reason: "waypoints must be finite",
                    }),
                    None => Ok(()),
                }
            }
            Motion::RandomGoals { room, min_pause_s, max_pause_s } => {
                let area_m2 = polygon_area(room).abs();
                if room.len() < 3 || !area_m2.is_finite() || area_m2 < 0.5 {
                    return Err(AgentError::DegeneratePolygon {
                        person,
                        vertices: room.len(),
                        area_m2,
                    });
                }
                super::error::check_range(
                    &model(),
                    "min_pause_s",
                    *min_pause_s,
                    0.0,
                    3600.0,
                    "0..=3600 s",
                )?;
                super::error::check_range(
                    &model(),
                    "max_pause_s",
                    *max_pause_s,
                    *min_pause_s,
                    3600.0,
                    "min_pause_s..=3600 s",
                )
            }
        }
    }
}

/// Distance at which an intermediate waypoint counts as passed, metres.
const PASS_RADIUS_M: f64 = 0.5;
/// Distance at which a final goal counts as reached, metres.
const ARRIVE_RADIUS_M: f64 = 0.25;
/// Within this distance of a final goal the desired speed falls linearly, metres.
const SLOW_RADIUS_M: f64 = 0.6;
/// The slowest a walker approaching a final goal wants to go, as a share of its desired speed
/// (people stop in a step or two; without a floor the social forces of nearby walls hold them
/// creeping just outside the arrival radius).
const MIN_APPROACH_FACTOR: f64 = 0.3;
/// A random goal not approached by 0.1 m within this time is replaced, seconds.
const STUCK_TIME_S: f64 = 3.0;
/// A random goal this close that has not been approached for [`SETTLE_TIME_S`] counts as
/// reached (a person stops near where they meant to go), metres.
const SETTLE_RADIUS_M: f64 = 0.6;
/// See [`SETTLE_RADIUS_M`], seconds.
const SETTLE_TIME_S: f64 = 0.5;
/// Clearance of random goals from the room boundary and obstacles, metres.
const GOAL_CLEARANCE_M: f64 = 0.6;

/// The run-time state of a [`Motion`].
#[derive(Debug)]
pub(crate) struct Navigator {
    motion: Motion,
    index: usize,
    goal: Option<Point2>,
    pause_s: f64,
    best_dist_m: f64,
    since_progress_s: f64,
    rng: StdRng,
}

impl Navigator {
    pub(crate) fn new(motion: Motion, seed: u64) -> Self {
        Self {
            motion,
            index: 0,
            goal: None,
            pause_s: 0.0,
            best_dist_m: f64::INFINITY,
            since_progress_s: 0.0,
            rng: StdRng::seed_from_u64(seed),
        }
    }

    pub(crate) fn motion(&self) -> &Motion {
        &self.motion
    }

    pub(crate) fn is_standing(&self) -> bool {
        matches!(self.motion, Motion::Standing)
    }

    /// The desired velocity direction (unit or zero) and speed factor in [0, 1] after `dt_s` at
    /// `position`.
    pub(crate) fn desired(
        &mut self,
        dt_s: f64,
        position: Point2,
        obstacles: &PlanarScene,
    ) -> (Point2, f64) {
        let Navigator { motion, index, goal, pause_s, best_dist_m, since_progress_s, rng } = self;
        match motion {
            Motion::Standing => (Point2::default(), 0.0),
            Motion::Waypoints { points, looped } => {
                let last = points.len() - 1;
                while *index < last && position.dist(points[*index]) < PASS_RADIUS_M {
                    *index += 1;
                }
                if *looped && *index == last && position.dist(points[last]) < PASS_RADIUS_M {
                    *index = 0;
                }
                Self::head_for(position, points[*index], !*looped && *index == last)
            }
            Motion::RandomGoals { room, min_pause_s, max_pause_s } => {
                if *pause_s > 0.0 {
                    *pause_s -= dt_s;
                    return (Point2::default(), 0.0);
                }
                let target = *goal.get_or_insert_with(|| {
                    *best_dist_m = f64::INFINITY;
                    *since_progress_s = 0.0;
                    draw_goal(rng, room, obstacles)
                });
                let dist = position.dist(target);
                if dist + 0.1 < *best_dist_m {
                    *best_dist_m = dist;
                    *since_progress_s = 0.0;
                } else {
                    *since_progress_s += dt_s;
                }
                if dist < ARRIVE_RADIUS_M
                    || (dist < SETTLE_RADIUS_M && *since_progress_s > SETTLE_TIME_S)
                {
                    *goal = None;
                    let (lo, hi) = (*min_pause_s, *max_pause_s);
                    *pause_s = if hi > lo { rng.random_range(lo..hi) } else { lo };
                    return (Point2::default(), 0.0);
                }
                if *since_progress_s > STUCK_TIME_S {
                    *goal = None;
                }
                Self::head_for(position, target, true)
            }
        }
    }

    fn head_for(position: Point2, target: Point2, final_goal: bool) -> (Point2, f64) {
        let d = target - position;
        let dist = d.norm();
        if dist < 1e-9 || (final_goal && dist < ARRIVE_RADIUS_M) {
            return (Point2::default(), 0.0);
        }
        let factor =
            if final_goal { (dist / SLOW_RADIUS_M).clamp(MIN_APPROACH_FACTOR, 1.0) } else { 1.0 };
        (d * (1.0 / dist), factor)
    }
}

/// Draws a goal inside `room` with clearance; falls back to the best of 200 tries.
fn draw_goal(rng: &mut StdRng, room: &[Point2], obstacles: &PlanarScene) -> Point2 {
    let (mut lo, mut hi) = (room[0], room[0]);
    for p in room {
        lo = Point2::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Point2::new(hi.x.max(p.x), hi.y.max(p.y));
    }
    let centroid = room.iter().fold(Point2::default(), |a, &p| a + p) * (1.0 / room.len() as f64);
    let mut best = (f64::NEG_INFINITY, centroid);
    for _ in 0..200 {
        let p = Point2::new(rng.random_range(lo.x..=hi.x), rng.random_range(lo.y..=hi.y));
        if !point_in_polygon(p, room) {
            continue;
        }
        let wall = polygon_boundary_distance(p, room);
        let obstacle =
            worst_obstacle(p, 0.0, obstacles).map_or(f64::INFINITY, |(c, _)| c.distance_m);
        let clearance = wall.min(obstacle);
        if clearance >= GOAL_CLEARANCE_M {
            return p;
        }
        if clearance > best.0 {
            best = (clearance, p);
        }
    }
    best.1
}
