//! The robot's own motion: standing still, or following a polyline at constant speed.
//!
//! The base is a unicycle (a differential-drive robot or a pallet truck driven from its fixed
//! axle). The path follower aims at a look-ahead point `lookahead_m` further along the path and
//! turns at `ω = clamp(k·α, ±ω_max)` with `α` the heading error to it; the forward speed is the
//! set speed times `max(0, cos α)` (so a robot facing away turns before it drives) and is cut in
//! the last step so the robot stops exactly at the final waypoint.

use super::error::{AgentError, Result, check_dt, check_range};
use super::geom::closest_on_segment;
use super::odometry::{OdometryModel, OdometryNoise, integrate_arc};
use scanbench_types::{Odometry, Point2, Pose2, Twist2, wrap_angle};

/// How the robot moves.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum RobotMotion {
    /// Stands still for the whole run (PeTra's recordings).
    Still,
    /// Follows the polyline from the start position through `waypoints`, then stops.
    Path {
        /// Waypoints, world, metres.
        waypoints: Vec<Point2>,
        /// Set forward speed, m/s.
        speed_mps: f64,
    },
}

/// Path follower gains and limits.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathFollowerConfig {
    /// Distance of the aim point ahead along the path, metres.
    pub lookahead_m: f64,
    /// Heading gain `k`, 1/s.
    pub heading_gain_per_s: f64,
    /// Largest yaw rate `ω_max`, rad/s.
    pub max_yaw_rate_radps: f64,
}

impl Default for PathFollowerConfig {
    fn default() -> Self {
        Self { lookahead_m: 0.4, heading_gain_per_s: 2.0, max_yaw_rate_radps: 1.0 }
    }
}

/// Longest control sub-step, seconds.
const MAX_SUBSTEP_S: f64 = 0.02;

/// The robot: true pose and velocity, and the odometry it reports.
#[derive(Debug)]
pub struct Robot {
    pose_in_world: Pose2,
    twist: Twist2,
    path: Vec<Point2>,
    speed_mps: f64,
    follower: PathFollowerConfig,
    segment: usize,
    finished: bool,
    odometry: OdometryModel,
    distance_m: f64,
    time_s: f64,
}

impl Robot {
    /// A robot at `start_in_world` moving by `motion`, reporting odometry with `noise` drawn from
    /// `seed`.
    pub fn new(
        start_in_world: Pose2,
        motion: RobotMotion,
        noise: OdometryNoise,
        seed: u64,
    ) -> Result<Self> {
        if !start_in_world.is_finite() {
            return Err(AgentError::InvalidParameter {
                model: "robot".into(),
                name: "start_in_world",
                value: f64::NAN,
                reason: "start pose must be finite",
            });
        }
        let (path, speed_mps, finished) = match motion {
            RobotMotion::Still => (vec![start_in_world.translation()], 0.0, true),
            RobotMotion::Path { waypoints, speed_mps } => {
                if waypoints.is_empty() {
                    return Err(AgentError::EmptyPath { model: "robot".into() });
                }
                check_range("robot", "speed_mps", speed_mps, 1e-3, 5.0, "0.001..=5 m/s")?;
                if let Some(p) = waypoints.iter().find(|p| !p.is_finite()) {
                    return Err(AgentError::InvalidParameter {
                        model: "robot".into(),
                        name: "waypoint",
                        value: if p.x.is_finite() { p.y } else { p.x },
                        reason: "waypoints must be finite",
                    });
                }
                let mut path = vec![start_in_world.translation()];
                path.extend(waypoints);
                (path, speed_mps, false)
            }
        };
        Ok(Self {
            pose_in_world: start_in_world,
            twist: Twist2::default(),
            path,
            speed_mps,
            follower: PathFollowerConfig::default(),
            segment: 0,
            finished,
            odometry: OdometryModel::new(noise, start_in_world, seed)?,
            distance_m: 0.0,
            time_s: 0.0,
        })
    }

    /// Replaces the path follower's gains.
    pub fn with_follower(mut self, follower: PathFollowerConfig) -> Result<Self> {
        check_range("robot", "lookahead_m", follower.lookahead_m, 0.01, 10.0, "0.01..=10 m")?;
        check_range("robot", "heading_gain_per_s", follower.heading_gain_per_s, 0.01, 100.0, "")?;
        check_range("robot", "max_yaw_rate_radps", follower.max_yaw_rate_radps, 0.01, 10.0, "")?;
        self.follower = follower;
        Ok(self)
    }

    /// True base pose, world.
    pub fn pose_in_world(&self) -> Pose2 {
        self.pose_in_world
    }

    /// True velocity, base frame.
    pub fn twist(&self) -> Twist2 {
        self.twist
    }

    /// The odometry the robot reports now.
    pub fn odometry(&self) -> Odometry {
        self.odometry.odometry()
    }

    /// Whether the robot has stopped for good (always true when standing still).
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// Distance driven so far, metres.
    pub fn distance_m(&self) -> f64 {
        self.distance_m
    }

    /// Simulated time, seconds.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Advances by `dt_s`.
    pub fn step(&mut self, dt_s: f64) -> Result<()> {
        check_dt("robot", dt_s)?;
        let n = (dt_s / MAX_SUBSTEP_S).ceil().max(1.0);
        let h = dt_s / n;
        let (mut ds_total, mut dth_total) = (0.0, 0.0);
        for _ in 0..n as u32 {
            let (v, w) = self.control(h);
            let (ds, dth) = (v * h, w * h);
            self.pose_in_world = integrate_arc(self.pose_in_world, ds, dth);
            self.odometry.record(ds, dth);
            self.distance_m += ds.abs();
            ds_total += ds;
            dth_total += dth;
        }
        self.odometry.end_step(dt_s);
        self.twist = Twist2 { vx_mps: ds_total / dt_s, vy_mps: 0.0, wz_radps: dth_total / dt_s };
        self.time_s += dt_s;
        Ok(())
    }

    /// Forward speed and yaw rate for the next `h` seconds.
    fn control(&mut self, h: f64) -> (f64, f64) {
        if self.finished {
            return (0.0, 0.0);
        }
        let pos = self.pose_in_world.translation();
        let last = self.path.len() - 1;
        // Advance past segments whose end the robot has reached.
        while self.segment < last.saturating_sub(1) {
            let (a, b) = (self.path[self.segment], self.path[self.segment + 1]);
            let ab = b - a;
            if ab.dot(ab) > 0.0 && (pos - a).dot(ab) < ab.dot(ab) {
                break;
            }
            self.segment += 1;
        }
        let (a, b) = (self.path[self.segment], self.path[(self.segment + 1).min(last)]);
        let on_path = closest_on_segment(pos, a, b);
        let mut remaining_m = on_path.dist(b);
        remaining_m += self.path[(self.segment + 1).min(last)..]
            .windows(2)
            .map(|w| w[0].dist(w[1]))
            .sum::<f64>();
        let final_point = self.path[last];
        if remaining_m < 1e-6 || pos.dist(final_point) < 1e-3 {
            self.finished = true;
            return (0.0, 0.0);
        }
        let aim = self.point_ahead(on_path, self.follower.lookahead_m);
        let to_aim = aim - pos;
        let alpha = if to_aim.norm() > 1e-9 {
            wrap_angle(to_aim.y.atan2(to_aim.x) - self.pose_in_world.yaw_rad)
        } else {
            0.0
        };
        let w_max = self.follower.max_yaw_rate_radps;
        let w = (self.follower.heading_gain_per_s * alpha).clamp(-w_max, w_max);
        let v = (self.speed_mps * alpha.cos().max(0.0)).min(remaining_m / h);
        (v, w)
    }

    /// The point `ahead_m` further along the path from `from` (on the current segment).
    fn point_ahead(&self, from: Point2, ahead_m: f64) -> Point2 {
        let mut left = ahead_m;
        let mut p = from;
        for k in self.segment + 1..self.path.len() {
            let q = self.path[k];
            let d = p.dist(q);
            if d >= left {
                return p + (q - p) * (left / d);
            }
            left -= d;
            p = q;
        }
        p
    }
}
