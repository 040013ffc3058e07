//! A constant-velocity Kalman filter in the plane, state `(x, y, vx, vy)` in metres and m/s.
//!
//! Process noise is white acceleration of spectral density `q` (m²/s³) on each axis, so over a
//! step `dt` the covariance grows by `q [[dt³/3, dt²/2], [dt²/2, dt]]` per axis; measurements
//! are positions with isotropic standard deviation `sigma` (m). (The original used OpenCV's
//! defaults, identity noise on positions scaled ×1000 and a unit time step per frame.)

use nalgebra::{Matrix2, Matrix2x4, Matrix4, Vector2, Vector4};
use scanbench_types::Point2;

/// Constant-velocity Kalman filter.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantVelocityKf {
    x: Vector4<f64>,
    p: Matrix4<f64>,
}

fn h() -> Matrix2x4<f64> {
    Matrix2x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0)
}

impl ConstantVelocityKf {
    /// Starts at `position` at rest, with position and velocity standard deviations.
    pub fn new(position: Point2, position_sigma_m: f64, velocity_sigma_mps: f64) -> Self {
        let (sp, sv) = (position_sigma_m.powi(2), velocity_sigma_mps.powi(2));
        Self {
            x: Vector4::new(position.x, position.y, 0.0, 0.0),
            p: Matrix4::from_diagonal(&Vector4::new(sp, sp, sv, sv)),
        }
    }

    fn transition(dt_s: f64) -> Matrix4<f64> {
        let mut f = Matrix4::identity();
        f[(0, 2)] = dt_s;
        f[(1, 3)] = dt_s;
        f
    }

    /// Advances the state by `dt_s` seconds under white acceleration of density
    /// `accel_psd_m2ps3`.
    pub fn predict(&mut self, dt_s: f64, accel_psd_m2ps3: f64) {
        let f = Self::transition(dt_s);
        let q = accel_psd_m2ps3;
        let (a, b, c) = (q * dt_s.powi(3) / 3.0, q * dt_s.powi(2) / 2.0, q * dt_s);
        let mut qm = Matrix4::zeros();
        for axis in 0..2 {
            qm[(axis, axis)] = a;
            qm[(axis, axis + 2)] = b;
            qm[(axis + 2, axis)] = b;
            qm[(axis + 2, axis + 2)] = c;
        }
        self.x = f * self.x;
        self.p = f * self.p * f.transpose() + qm;
    }

    /// The position the filter expects `dt_s` seconds from now (state unchanged).
    pub fn predicted_position(&self, dt_s: f64) -> Point2 {
        Point2::new(self.x[0] + dt_s * self.x[2], self.x[1] + dt_s * self.x[3])
    }

    /// Corrects with a measured position of standard deviation `sigma_m` (Joseph form).
    pub fn update(&mut self, z: Point2, sigma_m: f64) {
        let hm = h();
        let r = Matrix2::identity() * sigma_m.powi(2);
        let s = hm * self.p * hm.transpose() + r;
        let Some(s_inv) = s.try_inverse() else {
            return; // cannot happen with sigma_m > 0; keep the prediction
        };
        let k = self.p * hm.transpose() * s_inv;
        let innovation = Vector2::new(z.x, z.y) - hm * self.x;
        self.x += k * innovation;
        let i_kh = Matrix4::identity() - k * hm;
        self.p = i_kh * self.p * i_kh.transpose() + k * r * k.transpose();
    }

    /// Position estimate.
    pub fn position(&self) -> Point2 {
        Point2::new(self.x[0], self.x[1])
    }

    /// Velocity estimate, m/s.
    pub fn velocity(&self) -> Point2 {
        Point2::new(self.x[2], self.x[3])
    }

    /// State covariance (row-major 4 × 4, order x, y, vx, vy).
    pub fn covariance(&self) -> [[f64; 4]; 4] {
        let mut out = [[0.0; 4]; 4];
        for (r, row) in out.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = self.p[(r, c)];
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prediction_moves_at_the_estimated_velocity_and_grows_uncertainty() {
        let mut kf = ConstantVelocityKf::new(Point2::new(0.0, 0.0), 0.05, 1.0);
        // Measurements of a target moving at 1 m/s along x, every 0.1 s, noise-free.
        for k in 1..=50 {
            kf.predict(0.1, 0.5);
            kf.update(Point2::new(0.1 * k as f64, 0.0), 0.05);
        }
        let v = kf.velocity();
        assert!((v.x - 1.0).abs() < 0.02 && v.y.abs() < 1e-9, "velocity {v:?}");
        let p_before = kf.covariance()[0][0];
        kf.predict(1.0, 0.5);
        assert!((kf.position().x - 6.0).abs() < 0.03);
        // Growth at least q dt³ / 3 = 1/6 m² plus the velocity variance.
        assert!(kf.covariance()[0][0] > p_before + 0.5 / 3.0);
    }
}
