//! Wheel odometry as a robot reports it: the base pose in an `odom` frame that drifts from the
//! world.
//!
//! Each motion increment (distance `Δs`, turn `Δθ`) is reported as
//! `Δs' = (1 + k)·Δs + N(0, α_ss·|Δs|)` and
//! `Δθ' = Δθ + b·|Δs| + N(0, α_θs·|Δs| + α_θθ·|Δθ|)`: zero-mean noise whose variance grows
//! with the motion (as in the odometry motion model of Thrun, Burgard & Fox, *Probabilistic
//! Robotics*, §5.4, written per unit of motion so it does not depend on the time step), plus the
//! two systematic errors of Borenstein & Feng's UMBmark (1996): a wheel-scale error `k` and a
//! heading drift `b` per metre, drawn once per robot. A robot standing still reports no motion.
//! The reported pose integrates `Δs', Δθ'` along circular arcs from the true start pose, so the
//! `odom` frame coincides with the world at time 0 and drifts from it as the robot moves.

use super::error::{Result, check_range};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use scanbench_types::{Odometry, Pose2, Twist2, wrap_angle};

/// Odometry noise parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OdometryNoise {
    /// Variance of the distance increment per metre travelled `α_ss`, m²/m.
    pub trans_var_m2_per_m: f64,
    /// Variance of the heading increment per metre travelled `α_θs`, rad²/m.
    pub rot_var_rad2_per_m: f64,
    /// Variance of the heading increment per radian turned `α_θθ`, rad²/rad.
    pub rot_var_rad2_per_rad: f64,
    /// Standard deviation of the systematic distance scale error `k` (unitless).
    pub scale_error_sd: f64,
    /// Standard deviation of the systematic heading drift `b`, rad/m.
    pub yaw_drift_sd_rad_per_m: f64,
}

impl Default for OdometryNoise {
    /// A typical indoor differential-drive base: 1 cm/√m distance noise, 0.26°/√m and 1.8°/√rad
    /// heading noise, 0.5 % scale error and 0.1°/m heading drift (one standard deviation).
    fn default() -> Self {
        Self {
            trans_var_m2_per_m: 1e-4,
            rot_var_rad2_per_m: 2e-5,
            rot_var_rad2_per_rad: 1e-3,
            scale_error_sd: 0.005,
            yaw_drift_sd_rad_per_m: 0.1f64.to_radians(),
        }
    }
}

impl OdometryNoise {
    /// No noise: odometry equals the true motion.
    pub const ZERO: Self = Self {
        trans_var_m2_per_m: 0.0,
        rot_var_rad2_per_m: 0.0,
        rot_var_rad2_per_rad: 0.0,
        scale_error_sd: 0.0,
        yaw_drift_sd_rad_per_m: 0.0,
    };

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        let m = "odometry";
        check_range(m, "trans_var_m2_per_m", self.trans_var_m2_per_m, 0.0, 1.0, "0..=1")?;
        check_range(m, "rot_var_rad2_per_m", self.rot_var_rad2_per_m, 0.0, 1.0, "0..=1")?;
        check_range(m, "rot_var_rad2_per_rad", self.rot_var_rad2_per_rad, 0.0, 1.0, "0..=1")?;
        check_range(m, "scale_error_sd", self.scale_error_sd, 0.0, 0.2, "0..=0.2")?;
        check_range(m, "yaw_drift_sd_rad_per_m", self.yaw_drift_sd_rad_per_m, 0.0, 0.2, "0..=0.2")
    }
}

/// Moves `pose` by `ds` metres along a circular arc turning by `dth` radians.
pub(crate) fn integrate_arc(pose: Pose2, ds: f64, dth: f64) -> Pose2 {
    let half = dth / 2.0;
    let chord = if half.abs() > 1e-9 { ds * half.sin() / half } else { ds };
    let dir = pose.yaw_rad + half;
    Pose2::new(
        pose.x_m + chord * dir.cos(),
        pose.y_m + chord * dir.sin(),
        wrap_angle(pose.yaw_rad + dth),
    )
}

/// The odometry integrator of one robot.
#[derive(Debug)]
pub struct OdometryModel {
    noise: OdometryNoise,
    scale_error: f64,
    yaw_drift_rad_per_m: f64,
    pose_in_odom: Pose2,
    twist: Twist2,
    stamp_s: f64,
    step_ds_m: f64,
    step_dth_rad: f64,
    rng: StdRng,
}

impl OdometryModel {
    /// Starts reporting at `start_in_world` (the `odom` frame equals the world at time 0).
    pub fn new(noise: OdometryNoise, start_in_world: Pose2, seed: u64) -> Result<Self> {
        noise.validate()?;
        let mut rng = StdRng::seed_from_u64(seed);
        let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
        let scale_error = noise.scale_error_sd * normal();
        let yaw_drift_rad_per_m = noise.yaw_drift_sd_rad_per_m * normal();
        Ok(Self {
            noise,
            scale_error,
            yaw_drift_rad_per_m,
            pose_in_odom: start_in_world,
            twist: Twist2::default(),
            stamp_s: 0.0,
            step_ds_m: 0.0,
            step_dth_rad: 0.0,
            rng,
        })
    }

    /// Records a true motion increment of `ds` metres and `dth` radians.
    pub(crate) fn record(&mut self, ds: f64, dth: f64) {
        let mut normal = || -> f64 { StandardNormal.sample(&mut self.rng) };
        let n = &self.noise;
        let ds_var = n.trans_var_m2_per_m * ds.abs();
        let dth_var = n.rot_var_rad2_per_m * ds.abs() + n.rot_var_rad2_per_rad * dth.abs();
        let (z1, z2) = (normal(), normal());
        let ds_m = (1.0 + self.scale_error) * ds + ds_var.sqrt() * z1;
        let dth_m = dth + self.yaw_drift_rad_per_m * ds.abs() + dth_var.sqrt() * z2;
        self.pose_in_odom = integrate_arc(self.pose_in_odom, ds_m, dth_m);
        self.step_ds_m += ds_m;
        self.step_dth_rad += dth_m;
    }

    /// Closes a step of `dt_s` (> 0): the reported twist is the step's mean measured velocity.
    pub(crate) fn end_step(&mut self, dt_s: f64) {
        self.twist = Twist2 {
            vx_mps: self.step_ds_m / dt_s,
            vy_mps: 0.0,
            wz_radps: self.step_dth_rad / dt_s,
        };
        self.step_ds_m = 0.0;
        self.step_dth_rad = 0.0;
        self.stamp_s += dt_s;
    }

    /// The report now.
    pub fn odometry(&self) -> Odometry {
        Odometry { stamp_s: self.stamp_s, pose: self.pose_in_odom, twist: self.twist }
    }
}
