//! Errors of the agent models.

use thiserror::Error;

/// What can go wrong building or stepping an agent model. Every variant says what and where.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AgentError {
    /// A parameter is NaN, infinite, or outside its valid range.
    #[error("{model}: parameter `{name}` = {value} is invalid: {reason}")]
    InvalidParameter {
        /// The model (`gait`, `pallet 3`, `rtls`, ...).
        model: String,
        /// Parameter name, with its unit.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the valid range is.
        reason: &'static str,
    },
    /// A time step that is not finite and positive.
    #[error("{model}: time step {dt_s} s must be finite and > 0")]
    InvalidTimeStep {
        /// The model being stepped.
        model: &'static str,
        /// The offending step, seconds.
        dt_s: f64,
    },
    /// Two agents of one kind share an id.
    #[error("duplicate {kind} id {id}")]
    DuplicateId {
        /// `person`, `tag`, ...
        kind: &'static str,
        /// The repeated id.
        id: u32,
    },
    /// A polygon (a room for random goals) is degenerate.
    #[error("person {person}: room polygon has {vertices} vertices and area {area_m2} m^2")]
    DegeneratePolygon {
        /// Person whose motion uses it.
        person: u32,
        /// Number of vertices.
        vertices: usize,
        /// Absolute area, square metres.
        area_m2: f64,
    },
    /// A route or path has no points.
    #[error("{model}: path has no waypoints")]
    EmptyPath {
        /// The model (`person 2`, `robot`).
        model: String,
    },
    /// A person's leg disc intersects a static obstacle.
    #[error(
        "person {person}: {leg} leg at ({x_m:.3}, {y_m:.3}) m intersects an obstacle ({obstacle})"
    )]
    LegInObstacle {
        /// Person id.
        person: u32,
        /// `left` or `right`.
        leg: &'static str,
        /// Leg centre x, world, metres.
        x_m: f64,
        /// Leg centre y, world, metres.
        y_m: f64,
        /// Which obstacle (`segment 4`, `disc 0`).
        obstacle: String,
    },
    /// Two leg discs (of one person or of two people) overlap.
    #[error("legs of person {a} and person {b} overlap ({distance_m:.3} m apart)")]
    LegsOverlap {
        /// First person.
        a: u32,
        /// Second person (equal to `a` for a person's own legs).
        b: u32,
        /// Centre distance, metres.
        distance_m: f64,
    },
    /// More RTLS tags than the system has.
    #[error("rtls: {count} tags requested, the KIO system has {max}")]
    TooManyTags {
        /// Tags requested.
        count: usize,
        /// Tags available.
        max: usize,
    },
    /// An RTLS tag is carried by a person who is not in the crowd.
    #[error("rtls: tag {tag_id} is carried by unknown person {person}")]
    UnknownPerson {
        /// Tag id.
        tag_id: u32,
        /// Person id.
        person: u32,
    },
}

/// Result of the agent models.
pub type Result<T> = std::result::Result<T, AgentError>;

/// Checks that `value` is finite and within `[lo, hi]`.
pub(crate) fn check_range(
    model: &str,
    name: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    reason: &'static str,
) -> Result<()> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(AgentError::InvalidParameter { model: model.to_string(), name, value, reason })
    }
}

/// Checks a time step.
pub(crate) fn check_dt(model: &'static str, dt_s: f64) -> Result<()> {
    if dt_s.is_finite() && dt_s > 0.0 {
        Ok(())
    } else {
        Err(AgentError::InvalidTimeStep { model, dt_s })
    }
}
