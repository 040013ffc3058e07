//! Helbing's social force model (Helbing & Molnár 1995, *Phys. Rev. E* 51, 4282).
//!
//! Each person relaxes towards a desired velocity `v0·e` with relaxation time `τ` and is
//! repelled by other people through the elliptical potential `V(b) = V0·exp(-b/σ)`, where `b`
//! is the semi-minor axis of the ellipse through the person with the other at a focus and the
//! other's next step `v_b·Δt` along its axis, and by walls and obstacles through
//! `U(d) = U0·exp(-d/R)` with `d` the distance to the nearest point of the obstacle. Forces from
//! behind (outside the `2φ` field of view) are weighted by `c`. All quantities are per unit
//! mass. Parameters are the paper's: `τ = 0.5 s`, `V0 = 2.1 m²/s²`, `σ = 0.3 m`, `Δt = 2 s`,
//! `U0 = 10 m²/s²`, `R = 0.2 m`, `2φ = 200°`, `c = 0.5`, speed capped at `1.3·v0`. The robot
//! repels like an obstacle (a disc). The model alone does not prevent contact; the crowd adds
//! a projection step (see [`Crowd`](super::Crowd)).

use super::error::{Result, check_range};
use super::geom::{Clearance, disc_clearance, segment_clearance};
use crate::plane::{Disc, Segment};
use scanbench_types::Point2;

/// Parameters of the social force model, per unit mass.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SocialForceParams {
    /// Relaxation time towards the desired velocity `τ`, seconds.
    pub relaxation_time_s: f64,
    /// Strength of the person-person potential `V0`, m²/s².
    pub person_strength_m2ps2: f64,
    /// Range of the person-person potential `σ`, metres.
    pub person_range_m: f64,
    /// Step time `Δt` of the elliptical potential, seconds.
    pub step_time_s: f64,
    /// Strength of the obstacle potential `U0`, m²/s². Default 3, below Helbing and Molnár's
    /// 10: at 10 a wall 0.85 m away already balances a walker's drive as it slows for a goal,
    /// so people in the apartment's 3-4 m rooms crept at 0.1-0.3 m/s instead of walking
    /// (bodies are kept out of walls by the projection step, not by this force).
    pub obstacle_strength_m2ps2: f64,
    /// Range of the obstacle potential `R`, metres.
    pub obstacle_range_m: f64,
    /// Half the field of view `φ`, radians.
    pub view_half_angle_rad: f64,
    /// Weight of forces from outside the field of view `c`.
    pub behind_weight: f64,
    /// Maximum speed as a multiple of the desired speed.
    pub max_speed_factor: f64,
    /// Body radius kept clear of obstacles and other bodies by the projection step, metres.
    pub body_radius_m: f64,
    /// Interactions beyond this distance are ignored, metres.
    pub cutoff_m: f64,
}

impl Default for SocialForceParams {
    fn default() -> Self {
        Self {
            relaxation_time_s: 0.5,
            person_strength_m2ps2: 2.1,
            person_range_m: 0.3,
            step_time_s: 2.0,
            obstacle_strength_m2ps2: 3.0,
            obstacle_range_m: 0.2,
            view_half_angle_rad: 100f64.to_radians(),
            behind_weight: 0.5,
            max_speed_factor: 1.3,
            body_radius_m: 0.22,
            cutoff_m: 3.0,
        }
    }
}

impl SocialForceParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        let m = "social force";
        check_range(m, "relaxation_time_s", self.relaxation_time_s, 0.05, 10.0, "0.05..=10 s")?;
        check_range(m, "person_strength_m2ps2", self.person_strength_m2ps2, 0.0, 1e3, "0..=1e3")?;
        check_range(m, "person_range_m", self.person_range_m, 0.01, 5.0, "0.01..=5 m")?;
        check_range(m, "step_time_s", self.step_time_s, 0.0, 10.0, "0..=10 s")?;
        check_range(m, "obstacle_strength_m2ps2", self.obstacle_strength_m2ps2, 0.0, 1e3, "")?;
        check_range(m, "obstacle_range_m", self.obstacle_range_m, 0.01, 5.0, "0.01..=5 m")?;
        check_range(m, "view_half_angle_rad", self.view_half_angle_rad, 0.0, 3.2, "0..=π")?;
        check_range(m, "behind_weight", self.behind_weight, 0.0, 1.0, "0..=1")?;
        check_range(m, "max_speed_factor", self.max_speed_factor, 1.0, 3.0, "1..=3")?;
        check_range(m, "body_radius_m", self.body_radius_m, 0.05, 0.5, "0.05..=0.5 m")?;
        check_range(m, "cutoff_m", self.cutoff_m, 0.5, 50.0, "0.5..=50 m")
    }

    /// Field-of-view weight of an interaction whose source lies in direction `to_source` (unit)
    /// for a person heading along `e` (unit or zero).
    fn view_weight(&self, e: Point2, to_source: Point2) -> f64 {
        if e.dot(to_source) >= self.view_half_angle_rad.cos() { 1.0 } else { self.behind_weight }
    }

    /// Relaxation term `(v0·e - v) / τ`.
    pub(crate) fn driving(&self, desired_velocity: Point2, velocity: Point2) -> Point2 {
        (desired_velocity - velocity) * (1.0 / self.relaxation_time_s)
    }

    /// Repulsion of person `a` (at `pos_a`, desired direction `e_a`) by person `b`.
    pub(crate) fn person_force(
        &self,
        pos_a: Point2,
        e_a: Point2,
        pos_b: Point2,
        vel_b: Point2,
    ) -> Point2 {
        let r = pos_a - pos_b;
        let n1 = r.norm();
        if n1 > self.cutoff_m || n1 < 1e-9 {
            return Point2::default();
        }
        let s = vel_b * self.step_time_s;
        let rs = r - s;
        let n2 = rs.norm();
        let sum = n1 + n2;
        let b = 0.5 * (sum * sum - s.dot(s)).max(0.0).sqrt();
        let grad = if b > 1e-6 && n2 > 1e-9 {
            (r * (1.0 / n1) + rs * (1.0 / n2)) * (sum / (4.0 * b))
        } else {
            r * (1.0 / n1)
        };
        let magnitude =
            self.person_strength_m2ps2 / self.person_range_m * (-b / self.person_range_m).exp();
        grad * (magnitude * self.view_weight(e_a, r * (-1.0 / n1)))
    }

    /// Repulsion from an obstacle at clearance `c` (`c.away` points from it to the person).
    fn obstacle_force(&self, e_a: Point2, c: Clearance) -> Point2 {
        let d = c.distance_m.max(0.0);
        if d > self.cutoff_m {
            return Point2::default();
        }
        let magnitude = self.obstacle_strength_m2ps2 / self.obstacle_range_m
            * (-d / self.obstacle_range_m).exp();
        c.away * (magnitude * self.view_weight(e_a, -c.away))
    }

    /// Sum of the repulsions of segments and discs on a person at `pos_a`.
    pub(crate) fn obstacles_force(
        &self,
        pos_a: Point2,
        e_a: Point2,
        segments: &[Segment],
        discs: &[Disc],
    ) -> Point2 {
        let mut f = Point2::default();
        for s in segments {
            if let Some(c) = segment_clearance(pos_a, s) {
                f = f + self.obstacle_force(e_a, c);
            }
        }
        for d in discs {
            if let Some(c) = disc_clearance(pos_a, d.center, d.radius_m) {
                f = f + self.obstacle_force(e_a, c);
            }
        }
        f
    }

    /// Repulsion from a disc obstacle (the robot) of `radius_m` at `center`.
    pub(crate) fn disc_force(
        &self,
        pos_a: Point2,
        e_a: Point2,
        center: Point2,
        radius_m: f64,
    ) -> Point2 {
        disc_clearance(pos_a, center, radius_m)
            .map_or(Point2::default(), |c| self.obstacle_force(e_a, c))
    }
}
