//! Planar geometry: points, rigid poses and velocities in SI units.

use serde::{Deserialize, Serialize};
use std::ops::{Add, Mul, Neg, Sub};

/// A point or vector in the plane, metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point2 {
    /// x, metres (forward in a body frame).
    pub x: f64,
    /// y, metres (left in a body frame).
    pub y: f64,
}

impl Point2 {
    /// A point from its coordinates in metres.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }
    /// Dot product.
    pub fn dot(self, o: Self) -> f64 {
        self.x * o.x + self.y * o.y
    }
    /// z of the 3D cross product (positive when `o` is counter-clockwise of `self`).
    pub fn cross(self, o: Self) -> f64 {
        self.x * o.y - self.y * o.x
    }
    /// Euclidean length.
    pub fn norm(self) -> f64 {
        self.x.hypot(self.y)
    }
    /// Distance to another point.
    pub fn dist(self, o: Self) -> f64 {
        (self - o).norm()
    }
    /// Rotated counter-clockwise by `angle_rad`.
    pub fn rotated(self, angle_rad: f64) -> Self {
        let (s, c) = angle_rad.sin_cos();
        Self::new(c * self.x - s * self.y, s * self.x + c * self.y)
    }
    /// Both coordinates are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl Add for Point2 {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y)
    }
}
impl Sub for Point2 {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y)
    }
}
impl Mul<f64> for Point2 {
    type Output = Self;
    fn mul(self, k: f64) -> Self {
        Self::new(self.x * k, self.y * k)
    }
}
impl Neg for Point2 {
    type Output = Self;
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y)
    }
}

/// A rigid pose in the plane: the pose of a child frame expressed in a parent frame
/// (`robot_in_world`, `laser_in_base`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// Origin x in the parent frame, metres.
    pub x_m: f64,
    /// Origin y in the parent frame, metres.
    pub y_m: f64,
    /// Heading, radians, counter-clockwise from the parent's x axis.
    pub yaw_rad: f64,
}

impl Pose2 {
    /// The identity pose.
    pub const IDENTITY: Self = Self::new(0.0, 0.0, 0.0);

    /// A pose from position (metres) and heading (radians).
    pub const fn new(x_m: f64, y_m: f64, yaw_rad: f64) -> Self {
        Self { x_m, y_m, yaw_rad }
    }
    /// The origin as a point.
    pub fn translation(&self) -> Point2 {
        Point2::new(self.x_m, self.y_m)
    }
    /// Maps a point from the child frame to the parent frame.
    pub fn transform_point(&self, p_in_child: Point2) -> Point2 {
        p_in_child.rotated(self.yaw_rad) + self.translation()
    }
    /// Maps a point from the parent frame to the child frame.
    pub fn inverse_transform_point(&self, p_in_parent: Point2) -> Point2 {
        (p_in_parent - self.translation()).rotated(-self.yaw_rad)
    }
    /// `self ∘ child`: the pose of `child` (given in this pose's frame) in the parent frame.
    pub fn compose(&self, child: &Pose2) -> Pose2 {
        let t = self.transform_point(child.translation());
        Pose2::new(t.x, t.y, wrap_angle(self.yaw_rad + child.yaw_rad))
    }
    /// The inverse pose (parent expressed in the child frame).
    pub fn inverse(&self) -> Pose2 {
        let t = (-self.translation()).rotated(-self.yaw_rad);
        Pose2::new(t.x, t.y, wrap_angle(-self.yaw_rad))
    }
    /// All fields finite.
    pub fn is_finite(&self) -> bool {
        self.x_m.is_finite() && self.y_m.is_finite() && self.yaw_rad.is_finite()
    }
}

/// Wraps an angle to (-π, π].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let r = (a + PI).rem_euclid(TAU) - PI;
    if r <= -PI { r + TAU } else { r }
}

/// A planar velocity in a body frame (`geometry_msgs/Twist` restricted to the plane).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist2 {
    /// Forward velocity, m/s.
    pub vx_mps: f64,
    /// Leftward velocity, m/s.
    pub vy_mps: f64,
    /// Yaw rate, rad/s.
    pub wz_radps: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn compose_then_inverse_is_identity() {
        let a = Pose2::new(1.0, -2.0, 0.7);
        let b = Pose2::new(0.3, 0.4, -2.9);
        let ab = a.compose(&b);
        let back = a.inverse().compose(&ab);
        assert!((back.x_m - b.x_m).abs() < 1e-12);
        assert!((back.y_m - b.y_m).abs() < 1e-12);
        assert!((back.yaw_rad - b.yaw_rad).abs() < 1e-12);
    }

    #[test]
    fn transform_roundtrip_and_quarter_turn() {
        let pose = Pose2::new(2.0, 0.0, FRAC_PI_2);
        let p = pose.transform_point(Point2::new(1.0, 0.0));
        assert!((p.x - 2.0).abs() < 1e-12 && (p.y - 1.0).abs() < 1e-12);
        let q = pose.inverse_transform_point(p);
        assert!((q.x - 1.0).abs() < 1e-12 && q.y.abs() < 1e-12);
    }

    #[test]
    fn wrap_angle_range() {
        use std::f64::consts::PI;
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-15);
    }
}
