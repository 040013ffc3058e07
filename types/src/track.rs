//! Detector and tracker outputs.

use serde::{Deserialize, Serialize};

/// A scored point detection (a person or a leg) in some frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// x, metres.
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// Confidence in [0, 1]; higher is more confident.
    pub score: f32,
}

/// A tracked target's state at one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Track {
    /// Track id, stable across frames.
    pub id: u64,
    /// Position x, metres.
    pub x_m: f64,
    /// Position y, metres.
    pub y_m: f64,
    /// Velocity x, m/s.
    pub vx_mps: f64,
    /// Velocity y, m/s.
    pub vy_mps: f64,
    /// Confidence in [0, 1].
    pub score: f32,
}
