//! The leg invariant: legs never enter static obstacles or each other.
//!
//! A person's new legs are projected out of obstacles, the robot and other legs, then accepted
//! only if no leg disc intersects a static segment or disc, crosses one on its way, or overlaps
//! another leg (its own, or another person's as already updated this sub-step); otherwise the
//! person keeps its previous legs, which were valid against everything already placed. By
//! induction over people in id order, a valid start stays valid among static obstacles.

use super::crowd::RobotDisc;
use super::gait::LegPair;
use super::geom::{
    Clearance, disc_clearance, is_leg_disc, length, segment_clearance, segment_dist2,
};
use super::person::Person;
use crate::plane::{Disc, PlanarScene, Segment};
use scanbench_types::Point2;

/// Legs are pushed to this much more than contact distance, metres.
const LEG_MARGIN_M: f64 = 1e-3;
/// Projection passes per person and sub-step.
const LEG_PASSES: usize = 6;

/// What the leg guard did with a person's new legs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LegUpdate {
    /// Valid as the gait placed them.
    Accepted,
    /// Valid after projection.
    Corrected,
    /// Invalid even after projection: the previous legs were kept.
    Reverted,
}

/// The static obstacles near one person: those within the force cutoff, and the subset near
/// enough for the legs to touch.
pub(crate) struct Local {
    center: Point2,
    near_radius_m: f64,
    pub(crate) segments: Vec<Segment>,
    pub(crate) discs: Vec<Disc>,
    near_segments: Vec<Segment>,
    near_discs: Vec<Disc>,
}

impl Local {
    /// Obstacles within `radius_m` of `center`, and within `near_radius_m` (<= `radius_m`).
    pub(crate) fn gather(
        scene: &PlanarScene,
        center: Point2,
        radius_m: f64,
        near_radius_m: f64,
    ) -> Self {
        let near_radius_m = near_radius_m.min(radius_m);
        let (r2, near2) = (radius_m * radius_m, near_radius_m * near_radius_m);
        let mut local = Self {
            center,
            near_radius_m,
            segments: Vec::new(),
            discs: Vec::new(),
            near_segments: Vec::new(),
            near_discs: Vec::new(),
        };
        for s in &scene.segments {
            let d2 = segment_dist2(center, s.a, s.b);
            if d2 <= r2 {
                local.segments.push(*s);
                if d2 <= near2 {
                    local.near_segments.push(*s);
                }
            }
        }
        for d in scene.discs.iter().filter(|d| !is_leg_disc(d)) {
            let gap = length(center - d.center) - d.radius_m;
            if gap <= radius_m {
                local.discs.push(*d);
                if gap <= near_radius_m {
                    local.near_discs.push(*d);
                }
            }
        }
        local
    }

    /// Whether every obstacle within `reach_m` of `p` is in the near lists.
    fn covers(&self, p: Point2, reach_m: f64) -> bool {
        length(p - self.center) + reach_m <= self.near_radius_m
    }

    /// Clearances of `p` from every gathered obstacle.
    pub(crate) fn clearances(&self, p: Point2) -> impl Iterator<Item = Clearance> + '_ {
        let segs = self.segments.iter().filter_map(move |s| segment_clearance(p, s));
        let discs = self.discs.iter().filter_map(move |d| disc_clearance(p, d.center, d.radius_m));
        segs.chain(discs)
    }

    /// Pushes a disc of `radius_m` at `p` out of every near obstacle (one Gauss-Seidel pass);
    /// returns whether it moved.
    fn push_out(&self, p: &mut Point2, radius_m: f64) -> bool {
        let want = radius_m + LEG_MARGIN_M;
        let mut moved = false;
        for s in &self.near_segments {
            if let Some(c) = segment_clearance(*p, s)
                && c.distance_m < want
            {
                *p = *p + c.away * (want - c.distance_m);
                moved = true;
            }
        }
        for d in &self.near_discs {
            if let Some(c) = disc_clearance(*p, d.center, d.radius_m)
                && c.distance_m < want
            {
                *p = *p + c.away * (want - c.distance_m);
                moved = true;
            }
        }
        moved
    }

    /// Whether a leg of `radius_m` moving from `from` to `to` stays clear of every obstacle.
    fn leg_clear(&self, from: Point2, to: Point2, radius_m: f64) -> bool {
        let crossing = |a: Point2, b: Point2| {
            let (d1, d2) = ((b - a).cross(from - a), (b - a).cross(to - a));
            let (d3, d4) = ((to - from).cross(a - from), (to - from).cross(b - from));
            d1 * d2 < 0.0 && d3 * d4 < 0.0
        };
        let r2 = radius_m * radius_m;
        self.near_segments.iter().all(|s| segment_dist2(to, s.a, s.b) > r2 && !crossing(s.a, s.b))
            && self.near_discs.iter().all(|d| {
                let reach = d.radius_m + radius_m;
                segment_dist2(d.center, from, to) > reach * reach
            })
    }
}

/// Projects person `i`'s new legs and accepts them if they satisfy the invariant.
pub(crate) fn enforce_legs(
    people: &mut [Person],
    i: usize,
    local: &Local,
    obstacles: &PlanarScene,
    robot: Option<RobotDisc>,
) -> LegUpdate {
    let person = &people[i];
    let r = person.params.gait.leg_radius_m;
    let old = person.legs;
    let cand = person.gait.legs();
    let reach = r + 0.05;
    let covered =
        [old.left, old.right, cand.left, cand.right].iter().all(|&p| local.covers(p, reach));
    let refreshed;
    let local = if covered {
        local
    } else {
        let radius = leg_reach(person) + 1.0;
        refreshed = Local::gather(obstacles, person.body.position, radius, radius);
        &refreshed
    };
    let body_reach = leg_reach(person);
    let others: Vec<(Point2, f64)> = people
        .iter()
        .enumerate()
        .filter(|&(j, _)| j != i)
        .flat_map(|(_, q)| {
            let rq = q.params.gait.leg_radius_m;
            [(q.legs.left, rq), (q.legs.right, rq)]
        })
        .filter(|(q, rq)| length(*q - person.body.position) < body_reach + rq + 0.5)
        .collect();
    let mut legs = [cand.left, cand.right];
    for _ in 0..LEG_PASSES {
        let mut moved = false;
        for leg in &mut legs {
            let mut p = *leg;
            moved |= local.push_out(&mut p, r);
            if let Some(rd) = robot
                && let Some(c) = disc_clearance(p, rd.pose_in_world.translation(), rd.radius_m)
                && c.distance_m < r + LEG_MARGIN_M
            {
                p = p + c.away * (r + LEG_MARGIN_M - c.distance_m);
                moved = true;
            }
            for &(q, rq) in &others {
                if let Some(c) = disc_clearance(p, q, rq)
                    && c.distance_m < r + LEG_MARGIN_M
                {
                    p = p + c.away * (r + LEG_MARGIN_M - c.distance_m);
                    moved = true;
                }
            }
            *leg = p;
        }
        let d = legs[0] - legs[1];
        if d.norm() < 2.0 * r + LEG_MARGIN_M && d.norm() > 1e-12 {
            let fix = d * ((2.0 * r + LEG_MARGIN_M - d.norm()) / (2.0 * d.norm()));
            legs[0] = legs[0] + fix;
            legs[1] = legs[1] - fix;
            moved = true;
        }
        if !moved {
            break;
        }
    }
    let new = LegPair { left: legs[0], right: legs[1] };
    let widened;
    let local = if legs.iter().all(|&p| local.covers(p, r + 0.01)) {
        local
    } else {
        let c = person.body.position;
        let radius = legs.iter().map(|&p| length(p - c)).fold(body_reach, f64::max) + r + 0.1;
        widened = Local::gather(obstacles, c, radius, radius);
        &widened
    };
    let valid = legs[0].dist(legs[1]) > 2.0 * r
        && local.leg_clear(old.left, new.left, r)
        && local.leg_clear(old.right, new.right, r)
        && others.iter().all(|&(q, rq)| legs.iter().all(|l| l.dist(q) > r + rq));
    let person = &mut people[i];
    if !valid {
        person.gait.set_legs(old);
        return LegUpdate::Reverted;
    }
    person.legs = new;
    if new == cand {
        return LegUpdate::Accepted;
    }
    person.gait.set_legs(new);
    LegUpdate::Corrected
}

/// The farthest a leg disc of `p` reaches from its body centre now, metres.
pub(crate) fn leg_reach(p: &Person) -> f64 {
    let r = p.params.gait.leg_radius_m;
    let c = p.body.position;
    [p.legs.left, p.legs.right, p.gait.legs().left, p.gait.legs().right]
        .iter()
        .map(|l| l.dist(c) + r)
        .fold(0.0, f64::max)
}
