//! The walking-leg gait: where a person's two legs are, given the body's motion.
//!
//! Model (stated so it can be checked):
//! - **Cadence from speed** by the *walk ratio* of Sekiya & Nagasaki (1998, Gait & Posture 7):
//!   step length / cadence is nearly constant for a person across speeds, about
//!   0.0058-0.0068 m per step/min in healthy adults. With `v = L·C/60` this gives
//!   `C = sqrt(60 v / W)` steps/min and `L = sqrt(60 v W)` m; at 1.0-1.5 m/s and `W = 0.0062`,
//!   98-120 steps/min and 0.61-0.75 m steps. Cadence is clamped to `[min, max]_cadence_spm`
//!   and the step length is then `60 v / C`, so `v = L·C/60` always holds.
//! - **Phases**: one stride is two steps; each leg spends `stance_fraction` (0.6, Perry &
//!   Burnfield, *Gait Analysis*) of a stride on the ground and the rest in swing; the legs are
//!   half a stride apart, so there are two double-support periods of `stance_fraction - 0.5`
//!   each and never a moment with both feet in the air.
//! - **Placement**: a swinging foot heads for the spot under the body at touch-down, displaced
//!   `lateral_separation_m / 2` sideways and half the stance-time travel forward, so during its
//!   stance the foot is centred on the body and its mean velocity equals the body's. The swing
//!   follows a minimum-jerk profile `s(u) = 10u³ - 15u⁴ + 6u⁵` (zero velocity and acceleration
//!   at lift-off and touch-down) towards the target, re-aimed every step as the body turns.
//! - **Standing**: below `walk_stop_speed_mps` the feet stop stepping (a foot that is more than
//!   `foot_tolerance_m` from its standing spot takes one more step); planted legs then show
//!   postural sway (0.2 and 0.45 Hz components) and slow lateral shifts of weight, as seen by a
//!   scan plane low on the shank.
//!
//! The leg centre reported is the shank's section at the scan height, taken to be above the
//! foot's ground point.

use super::error::{Result, check_dt, check_range};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use scanbench_types::Point2;
use std::f64::consts::TAU;

/// Per-person gait parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitParams {
    /// Leg radius at the scan height, metres (0.05-0.08).
    pub leg_radius_m: f64,
    /// Lateral distance between the leg centres, metres (0.15-0.25, more than two radii).
    pub lateral_separation_m: f64,
    /// Walk ratio: step length over cadence, metres per (step/min) (Sekiya & Nagasaki 1998).
    pub walk_ratio_m_per_spm: f64,
    /// Fraction of a stride a foot is on the ground (0.55-0.75; 0.6 in normal walking).
    pub stance_fraction: f64,
    /// Lowest cadence, steps per minute (slow walking and standing steps).
    pub min_cadence_spm: f64,
    /// Highest cadence, steps per minute.
    pub max_cadence_spm: f64,
    /// Body speed above which a standing person starts walking, m/s.
    pub walk_start_speed_mps: f64,
    /// Body speed below which a walking person stops stepping, m/s.
    pub walk_stop_speed_mps: f64,
    /// A planted foot farther than this from its standing spot steps to it, metres.
    pub foot_tolerance_m: f64,
    /// Amplitude of postural sway at the scan height while standing, metres.
    pub sway_amplitude_m: f64,
    /// Amplitude of lateral weight shifts at the scan height while standing, metres.
    pub weight_shift_m: f64,
    /// Period of a full left-right-left weight shift, seconds.
    pub weight_shift_period_s: f64,
}

impl Default for GaitParams {
    fn default() -> Self {
        Self {
            leg_radius_m: 0.065,
            lateral_separation_m: 0.2,
            walk_ratio_m_per_spm: 0.0062,
            stance_fraction: 0.6,
            min_cadence_spm: 70.0,
            max_cadence_spm: 140.0,
            walk_start_speed_mps: 0.2,
            walk_stop_speed_mps: 0.1,
            foot_tolerance_m: 0.08,
            sway_amplitude_m: 0.006,
            weight_shift_m: 0.015,
            weight_shift_period_s: 12.0,
        }
    }
}

impl GaitParams {
    /// Draws a person's parameters: leg radius 0.05-0.08 m, lateral separation from
    /// max(0.15, 2r + 0.03) to 0.25 m, walk ratio 0.0058-0.0066, weight-shift period 8-16 s.
    pub fn draw(rng: &mut StdRng) -> Self {
        let leg_radius_m: f64 = rng.random_range(0.05..0.08);
        let min_sep = (2.0 * leg_radius_m + 0.03).max(0.15);
        Self {
            leg_radius_m,
            lateral_separation_m: rng.random_range(min_sep..0.25),
            walk_ratio_m_per_spm: rng.random_range(0.0058..0.0066),
            weight_shift_period_s: rng.random_range(8.0..16.0),
            ..Self::default()
        }
    }

    /// Checks every field; `model` names the owner in the error.
    pub fn validate(&self, model: &str) -> Result<()> {
        check_range(model, "leg_radius_m", self.leg_radius_m, 0.01, 0.2, "0.01..=0.2 m")?;
        check_range(
            model,
            "lateral_separation_m",
            self.lateral_separation_m,
            2.0 * self.leg_radius_m + 0.005,
            0.6,
            "more than 2 leg radii + 5 mm, at most 0.6 m",
        )?;
        check_range(model, "walk_ratio_m_per_spm", self.walk_ratio_m_per_spm, 1e-3, 0.02, "")?;
        check_range(model, "stance_fraction", self.stance_fraction, 0.55, 0.75, "0.55..=0.75")?;
        check_range(model, "min_cadence_spm", self.min_cadence_spm, 20.0, 200.0, "20..=200")?;
        check_range(
            model,
            "max_cadence_spm",
            self.max_cadence_spm,
            self.min_cadence_spm,
            240.0,
            "min_cadence_spm..=240",
        )?;
        check_range(model, "walk_stop_speed_mps", self.walk_stop_speed_mps, 0.0, 1.0, "0..=1")?;
        check_range(
            model,
            "walk_start_speed_mps",
            self.walk_start_speed_mps,
            self.walk_stop_speed_mps,
            1.0,
            "walk_stop_speed_mps..=1",
        )?;
        check_range(model, "foot_tolerance_m", self.foot_tolerance_m, 0.005, 0.5, "")?;
        check_range(model, "sway_amplitude_m", self.sway_amplitude_m, 0.0, 0.05, "0..=0.05 m")?;
        check_range(model, "weight_shift_m", self.weight_shift_m, 0.0, 0.05, "0..=0.05 m")?;
        check_range(model, "weight_shift_period_s", self.weight_shift_period_s, 1.0, 600.0, "")
    }

    /// Cadence at a body speed, steps per minute.
    pub fn cadence_spm(&self, speed_mps: f64) -> f64 {
        (60.0 * speed_mps.max(0.0) / self.walk_ratio_m_per_spm)
            .sqrt()
            .clamp(self.min_cadence_spm, self.max_cadence_spm)
    }

    /// Step length at a body speed, metres (`60 v / cadence`).
    pub fn step_length_m(&self, speed_mps: f64) -> f64 {
        60.0 * speed_mps.max(0.0) / self.cadence_spm(speed_mps)
    }
}

/// The body's state the gait follows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Body centre, world, metres.
    pub position: Point2,
    /// Facing direction, radians (legs are placed either side of it).
    pub heading_rad: f64,
    /// Body velocity, world, m/s.
    pub velocity: Point2,
}

/// Whether a foot is on the ground or in the air.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FootPhase {
    /// Planted: the foot does not move.
    Stance,
    /// In the air, moving to its next footfall.
    Swing,
}

/// The two leg centres, world, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegPair {
    /// Left leg centre.
    pub left: Point2,
    /// Right leg centre.
    pub right: Point2,
}

#[derive(Debug, Clone, Copy)]
struct Foot {
    /// Ground point, world, metres.
    position: Point2,
    swinging: bool,
    /// Local phase at the last update, in [0, 1).
    phase: f64,
}

/// Minimum-jerk position profile on [0, 1].
fn min_jerk(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
}

/// The largest phase advance of one internal sub-step.
const MAX_PHASE_STEP: f64 = 0.02;

/// The gait state of one person. Index 0 is the left foot, 1 the right.
#[derive(Debug, Clone)]
pub struct Gait {
    params: GaitParams,
    /// Stride phase of the left foot, [0, 1); the right foot is half a stride later.
    phase: f64,
    feet: [Foot; 2],
    walking: bool,
    /// 0 while walking, ramping to 1 when standing still (scales sway).
    stand_weight: f64,
    time_s: f64,
    sway_phases_rad: [f64; 5],
    steps_taken: u64,
    offset: Point2,
    heading_rad: f64,
}

impl Gait {
    /// A standing gait with both feet at their standing spots beside `body`.
    pub fn new(params: GaitParams, body: &BodyState, seed: u64) -> Result<Self> {
        params.validate("gait")?;
        let mut rng = StdRng::seed_from_u64(seed);
        let sway_phases_rad = std::array::from_fn(|_| rng.random_range(0.0..TAU));
        let mut gait = Self {
            params,
            phase: 0.0,
            feet: [Foot { position: body.position, swinging: false, phase: 0.0 }; 2],
            walking: false,
            stand_weight: 1.0,
            time_s: 0.0,
            sway_phases_rad,
            steps_taken: 0,
            offset: Point2::default(),
            heading_rad: body.heading_rad,
        };
        for side in 0..2 {
            gait.feet[side].position = gait.stand_spot(side, body);
            gait.feet[side].phase = gait.local_phase(side);
        }
        gait.offset = gait.sway_offset();
        Ok(gait)
    }

    /// The parameters.
    pub fn params(&self) -> &GaitParams {
        &self.params
    }

    /// Leg centres at the current time.
    pub fn legs(&self) -> LegPair {
        LegPair {
            left: self.feet[0].position + self.offset,
            right: self.feet[1].position + self.offset,
        }
    }

    /// Phase of the left and right foot.
    pub fn phases(&self) -> [FootPhase; 2] {
        self.feet.map(|f| if f.swinging { FootPhase::Swing } else { FootPhase::Stance })
    }

    /// Whether the person is walking (as opposed to standing).
    pub fn is_walking(&self) -> bool {
        self.walking
    }

    /// Number of steps (lift-offs) taken so far.
    pub fn steps_taken(&self) -> u64 {
        self.steps_taken
    }

    /// Moves the legs to `legs` (a correction by the crowd's projection step).
    pub fn set_legs(&mut self, legs: LegPair) {
        self.feet[0].position = legs.left - self.offset;
        self.feet[1].position = legs.right - self.offset;
    }

    /// Advances by `dt_s` following `body` (its state at the end of the step).
    pub fn step(&mut self, dt_s: f64, body: &BodyState) -> Result<()> {
        check_dt("gait", dt_s)?;
        let speed = body.velocity.norm();
        if self.walking && speed < self.params.walk_stop_speed_mps {
            self.walking = false;
        } else if !self.walking && speed > self.params.walk_start_speed_mps {
            self.walking = true;
            self.initiate(body);
        }
        self.heading_rad = body.heading_rad;
        let freq_hz = self.params.cadence_spm(speed) / 120.0;
        let substeps = ((freq_hz * dt_s) / MAX_PHASE_STEP).ceil().max(1.0);
        let h = dt_s / substeps;
        for _ in 0..substeps as u32 {
            self.substep(h, freq_hz, body);
        }
        let settled = !self.walking && self.feet.iter().all(|f| !f.swinging);
        let target = if settled { 1.0 } else { 0.0 };
        self.stand_weight += (target - self.stand_weight).clamp(-dt_s, dt_s);
        self.time_s += dt_s;
        self.offset = self.sway_offset();
        self.separate_feet();
        Ok(())
    }

    /// Gait initiation: the rear foot (along the body's velocity) lifts off at once.
    fn initiate(&mut self, body: &BodyState) {
        if self.feet.iter().any(|f| f.swinging) {
            return;
        }
        let behind = |side: usize| (self.feet[side].position - body.position).dot(body.velocity);
        let side = if behind(0) <= behind(1) { 0 } else { 1 };
        let just_before_lift = self.params.stance_fraction - 1e-9;
        self.phase = (just_before_lift - 0.5 * side as f64).rem_euclid(1.0);
        for s in 0..2 {
            self.feet[s].phase = self.local_phase(s);
        }
    }

    fn local_phase(&self, side: usize) -> f64 {
        (self.phase + 0.5 * side as f64).rem_euclid(1.0)
    }

    /// Unit vector to the body's left.
    fn left_dir(&self) -> Point2 {
        Point2::new(-self.heading_rad.sin(), self.heading_rad.cos())
    }

    fn side_sign(side: usize) -> f64 {
        if side == 0 { 1.0 } else { -1.0 }
    }

    fn stand_spot(&self, side: usize, body: &BodyState) -> Point2 {
        body.position
            + self.left_dir() * (Self::side_sign(side) * self.params.lateral_separation_m / 2.0)
    }

    /// Where a swinging foot at local phase `psi` will touch down.
    fn target(&self, side: usize, psi: f64, freq_hz: f64, body: &BodyState) -> Point2 {
        let beta = self.params.stance_fraction;
        let remaining_s = (1.0 - psi) / freq_hz;
        let lead_s = beta / (2.0 * freq_hz);
        self.stand_spot(side, body) + body.velocity * (remaining_s + lead_s)
    }

    fn substep(&mut self, h: f64, freq_hz: f64, body: &BodyState) {
        let beta = self.params.stance_fraction;
        self.phase = (self.phase + freq_hz * h).rem_euclid(1.0);
        for side in 0..2 {
            let old = self.feet[side].phase;
            let new = self.local_phase(side);
            let wrapped = new < old;
            let foot = self.feet[side];
            if foot.swinging {
                // On touch-down the phase may overshoot 1: aim where the foot lands at 1.
                let target =
                    self.target(side, if wrapped { 1.0 + new } else { new }, freq_hz, body);
                if wrapped {
                    self.feet[side].position = target;
                    self.feet[side].swinging = false;
                } else {
                    let (s_old, s_new) = (
                        min_jerk((old - beta) / (1.0 - beta)),
                        min_jerk((new - beta) / (1.0 - beta)),
                    );
                    let frac = if s_old < 1.0 { (s_new - s_old) / (1.0 - s_old) } else { 1.0 };
                    let p = foot.position;
                    self.feet[side].position = p + (target - p) * frac;
                }
            } else if old < beta && new >= beta && !wrapped {
                let out_of_place =
                    foot.position.dist(self.stand_spot(side, body)) > self.params.foot_tolerance_m;
                if self.walking || out_of_place {
                    self.feet[side].swinging = true;
                    self.steps_taken += 1;
                }
            }
            self.feet[side].phase = new;
        }
    }

    fn sway_offset(&self) -> Point2 {
        let p = &self.params;
        let t = self.time_s;
        let ph = &self.sway_phases_rad;
        let fwd = (0.6 * (TAU * 0.2 * t + ph[0]).sin() + 0.4 * (TAU * 0.45 * t + ph[1]).sin())
            * p.sway_amplitude_m;
        let side = (0.6 * (TAU * 0.23 * t + ph[2]).sin() + 0.4 * (TAU * 0.41 * t + ph[3]).sin())
            * p.sway_amplitude_m;
        // A smoothed square wave: weight rests on one leg, then shifts over to the other.
        let shift = (2.0 * (TAU * t / p.weight_shift_period_s + ph[4]).sin()).tanh() / 2f64.tanh();
        let lateral = side + shift * p.weight_shift_m;
        let heading = Point2::new(self.heading_rad.cos(), self.heading_rad.sin());
        (heading * fwd + self.left_dir() * lateral) * self.stand_weight
    }

    /// Keeps the two legs more than two radii (plus 1 cm) apart by moving the swinging foot.
    fn separate_feet(&mut self) {
        let min_dist = 2.0 * self.params.leg_radius_m + 0.01;
        let d = self.feet[0].position - self.feet[1].position;
        let n = d.norm();
        if n >= min_dist {
            return;
        }
        let dir = if n > 1e-9 { d * (1.0 / n) } else { self.left_dir() };
        let push = min_dist - n;
        match (self.feet[0].swinging, self.feet[1].swinging) {
            (true, false) => self.feet[0].position = self.feet[0].position + dir * push,
            (false, true) => self.feet[1].position = self.feet[1].position - dir * push,
            _ => {
                self.feet[0].position = self.feet[0].position + dir * (push / 2.0);
                self.feet[1].position = self.feet[1].position - dir * (push / 2.0);
            }
        }
    }
}
