//! The crowd: steps every person and enforces the leg invariant.
//!
//! One step of `dt_s` is split into sub-steps of at most 25 ms. Each sub-step: every person's
//! motion mode gives a desired velocity; the social-force accelerations are computed for all
//! people from the same state (so the result does not depend on iteration order); velocities and
//! positions are integrated (semi-implicit Euler); bodies are projected out of obstacles, the
//! robot and each other (body radius from [`SocialForceParams`]); the gaits advance; finally the
//! legs are projected out of obstacles, the robot and other legs, person by person in id order.
//!
//! **Leg invariant.** A person's new legs are accepted only if no leg disc intersects a static
//! segment or disc, crosses one on its way, or overlaps another leg (its own or another person's
//! as already updated); otherwise the person keeps its previous legs, which were valid against
//! everything already placed. Given a valid start ([`Crowd::validate`]) and static obstacles,
//! legs therefore never enter walls or each other. The robot is kept out on a best-effort basis
//! only (it moves on its own and may drive into a person).

use super::error::{AgentError, Result, check_dt, check_range};
use super::geom::disc_clearance;
use super::leg_guard::{LegUpdate, Local, enforce_legs, leg_reach};
use super::person::{Person, PersonTruth};
use super::social_force::SocialForceParams;
use crate::plane::{Disc, MaterialId, PlanarScene};
use scanbench_types::{HitKind, Point2, Pose2, wrap_angle};

/// The robot as the people see it: a disc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotDisc {
    /// Robot base pose, world.
    pub pose_in_world: Pose2,
    /// Radius of the robot's footprint, metres.
    pub radius_m: f64,
}

/// Longest internal sub-step, seconds.
const MAX_SUBSTEP_S: f64 = 0.025;
/// Time constant of the heading following the velocity, seconds.
const HEADING_TAU_S: f64 = 0.3;

/// Every person of a scene, stepped together.
#[derive(Debug)]
pub struct Crowd {
    people: Vec<Person>,
    params: SocialForceParams,
    leg_material: MaterialId,
    time_s: f64,
    corrected: u64,
    reverted: u64,
}

impl Crowd {
    /// A crowd with the default (Helbing & Molnár) parameters; people are ordered by id.
    pub fn new(mut people: Vec<Person>) -> Result<Self> {
        people.sort_by_key(|p| p.id);
        if let Some(w) = people.windows(2).find(|w| w[0].id == w[1].id) {
            return Err(AgentError::DuplicateId { kind: "person", id: w[0].id });
        }
        Ok(Self {
            people,
            params: SocialForceParams::default(),
            leg_material: 0,
            time_s: 0.0,
            corrected: 0,
            reverted: 0,
        })
    }

    /// Replaces the social force parameters.
    pub fn with_params(mut self, params: SocialForceParams) -> Result<Self> {
        params.validate()?;
        self.params = params;
        Ok(self)
    }

    /// Sets the material of the leg discs.
    pub fn with_leg_material(mut self, material: MaterialId) -> Self {
        self.leg_material = material;
        self
    }

    /// The people, in id order.
    pub fn people(&self) -> &[Person] {
        &self.people
    }

    /// Simulated time, seconds.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// How many leg updates the projection corrected, and how many it rejected (the legs kept
    /// their previous positions).
    pub fn projection_counts(&self) -> (u64, u64) {
        (self.corrected, self.reverted)
    }

    /// Checks the leg invariant now: no leg intersects a static obstacle of `obstacles` (leg
    /// discs in it are ignored) and no two legs overlap.
    pub fn validate(&self, obstacles: &PlanarScene) -> Result<()> {
        for (i, p) in self.people.iter().enumerate() {
            let r = p.params.gait.leg_radius_m;
            for (leg, pos) in [("left", p.legs.left), ("right", p.legs.right)] {
                if let Some((c, what)) = super::geom::worst_obstacle(pos, r, obstacles)
                    && c.distance_m <= r
                {
                    return Err(AgentError::LegInObstacle {
                        person: p.id,
                        leg,
                        x_m: pos.x,
                        y_m: pos.y,
                        obstacle: what,
                    });
                }
            }
            let own = p.legs.left.dist(p.legs.right);
            if own <= 2.0 * r {
                return Err(AgentError::LegsOverlap { a: p.id, b: p.id, distance_m: own });
            }
            for q in &self.people[i + 1..] {
                let rq = q.params.gait.leg_radius_m;
                for a in [p.legs.left, p.legs.right] {
                    for b in [q.legs.left, q.legs.right] {
                        if a.dist(b) <= r + rq {
                            let distance_m = a.dist(b);
                            return Err(AgentError::LegsOverlap { a: p.id, b: q.id, distance_m });
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Advances every person by `dt_s` among the static `obstacles` and the robot.
    pub fn step(
        &mut self,
        dt_s: f64,
        obstacles: &PlanarScene,
        robot: Option<RobotDisc>,
    ) -> Result<()> {
        check_dt("crowd", dt_s)?;
        if let Some(r) = robot {
            check_range("crowd", "robot radius_m", r.radius_m, 0.0, 10.0, "0..=10 m")?;
            if !r.pose_in_world.is_finite() {
                return Err(AgentError::InvalidParameter {
                    model: "crowd".into(),
                    name: "robot pose_in_world",
                    value: f64::NAN,
                    reason: "robot pose must be finite",
                });
            }
        }
        let n = (dt_s / MAX_SUBSTEP_S).ceil().max(1.0);
        let h = dt_s / n;
        // Gather each person's obstacles once per step, wide enough for the whole step's travel.
        let sf = self.params;
        let locals: Vec<Local> = self
            .people
            .iter()
            .map(|p| {
                let travel = 2.0 * sf.max_speed_factor * p.params.desired_speed_mps * dt_s;
                let near = leg_reach(p) + 0.5 + travel;
                Local::gather(obstacles, p.body.position, (sf.cutoff_m + travel).max(near), near)
            })
            .collect();
        for _ in 0..n as u32 {
            self.substep(h, &locals, obstacles, robot)?;
        }
        self.time_s += dt_s;
        Ok(())
    }

    fn substep(
        &mut self,
        h: f64,
        locals: &[Local],
        obstacles: &PlanarScene,
        robot: Option<RobotDisc>,
    ) -> Result<()> {
        let sf = self.params;
        for p in &mut self.people {
            let (e, factor) = p.nav.desired(h, p.body.position, obstacles);
            p.desired_velocity = e * (p.params.desired_speed_mps * factor);
        }
        let acc: Vec<Point2> =
            (0..self.people.len()).map(|i| self.acceleration(i, &locals[i], robot)).collect();
        for (i, p) in self.people.iter_mut().enumerate() {
            if p.nav.is_standing() {
                continue;
            }
            let mut v = p.body.velocity + acc[i] * h;
            let v_max = sf.max_speed_factor * p.params.desired_speed_mps;
            if v.norm() > v_max {
                v = v * (v_max / v.norm());
            }
            p.body.velocity = v;
            p.body.position = p.body.position + v * h;
        }
        self.project_bodies(locals, robot);
        for p in &mut self.people {
            let v = p.body.velocity;
            if !p.nav.is_standing() && v.norm() > 0.1 {
                let turn = wrap_angle(v.y.atan2(v.x) - p.body.heading_rad);
                p.body.heading_rad =
                    wrap_angle(p.body.heading_rad + turn * (h / HEADING_TAU_S).min(1.0));
            }
            p.gait.step(h, &p.body)?;
        }
        for (i, local) in locals.iter().enumerate() {
            match enforce_legs(&mut self.people, i, local, obstacles, robot) {
                LegUpdate::Accepted => {}
                LegUpdate::Corrected => self.corrected += 1,
                LegUpdate::Reverted => self.reverted += 1,
            }
        }
        Ok(())
    }

    fn acceleration(&self, i: usize, local: &Local, robot: Option<RobotDisc>) -> Point2 {
        let sf = &self.params;
        let p = &self.people[i];
        let dv = p.desired_velocity;
        let e = if dv.norm() > 1e-9 {
            dv * (1.0 / dv.norm())
        } else {
            Point2::new(p.body.heading_rad.cos(), p.body.heading_rad.sin())
        };
        let mut a = sf.driving(dv, p.body.velocity);
        for (j, q) in self.people.iter().enumerate() {
            if j != i {
                a = a + sf.person_force(p.body.position, e, q.body.position, q.body.velocity);
            }
        }
        a = a + sf.obstacles_force(p.body.position, e, &local.segments, &local.discs);
        if let Some(r) = robot {
            a = a + sf.disc_force(p.body.position, e, r.pose_in_world.translation(), r.radius_m);
        }
        a
    }

    /// Pushes body discs out of obstacles, the robot and each other; removes the approaching
    /// velocity component.
    fn project_bodies(&mut self, locals: &[Local], robot: Option<RobotDisc>) {
        let rb = self.params.body_radius_m;
        for (i, local) in locals.iter().enumerate() {
            if self.people[i].nav.is_standing() {
                continue;
            }
            let mut pos = self.people[i].body.position;
            let mut vel = self.people[i].body.velocity;
            let push = |pos: &mut Point2, vel: &mut Point2, away: Point2, depth: f64| {
                *pos = *pos + away * depth;
                let into = vel.dot(away);
                if into < 0.0 {
                    *vel = *vel - away * into;
                }
            };
            for (j, q) in self.people.iter().enumerate() {
                if j != i
                    && let Some(c) = disc_clearance(pos, q.body.position, 0.0)
                    && c.distance_m < 2.0 * rb
                {
                    push(&mut pos, &mut vel, c.away, 2.0 * rb - c.distance_m);
                }
            }
            if let Some(r) = robot
                && let Some(c) = disc_clearance(pos, r.pose_in_world.translation(), r.radius_m)
                && c.distance_m < rb
            {
                push(&mut pos, &mut vel, c.away, rb - c.distance_m);
            }
            for _ in 0..3 {
                let worst = local
                    .clearances(pos)
                    .filter(|c| c.distance_m < rb)
                    .min_by(|a, b| a.distance_m.total_cmp(&b.distance_m));
                match worst {
                    Some(c) => push(&mut pos, &mut vel, c.away, rb - c.distance_m),
                    None => break,
                }
            }
            self.people[i].body.position = pos;
            self.people[i].body.velocity = vel;
        }
    }

    /// The leg discs, in id order, left then right, labelled with the person.
    pub fn planar(&self) -> Vec<Disc> {
        self.people
            .iter()
            .flat_map(|p| {
                let radius_m = p.params.gait.leg_radius_m;
                let material = self.leg_material;
                [
                    Disc {
                        center: p.legs.left,
                        radius_m,
                        label: HitKind::LeftLeg { person: p.id },
                        material,
                    },
                    Disc {
                        center: p.legs.right,
                        radius_m,
                        label: HitKind::RightLeg { person: p.id },
                        material,
                    },
                ]
            })
            .collect()
    }

    /// Exact ground truth of every person, in id order.
    pub fn truth(&self) -> Vec<PersonTruth> {
        self.people.iter().map(Person::truth).collect()
    }
}
