//! Errors of the PeTra pipeline.

/// What can go wrong in rasterising, post-processing, the model seam or the tracker.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PetraError {
    /// A configuration field has a value the pipeline cannot work with.
    #[error("invalid PeTra configuration: `{field}` {reason}")]
    InvalidConfig {
        /// The offending field.
        field: &'static str,
        /// Why it is rejected.
        reason: String,
    },
    /// A map does not have the size the configuration expects.
    #[error("{what}: expected a {expected}×{expected} map ({expected_len} cells), got {got} cells")]
    MapSize {
        /// Which map.
        what: &'static str,
        /// Expected side, pixels.
        expected: usize,
        /// Expected number of cells.
        expected_len: usize,
        /// Number of cells received.
        got: usize,
    },
    /// A scan whose angles cannot be used.
    #[error("scan at t = {stamp_s} s: {reason}")]
    BadScan {
        /// Scan stamp, seconds.
        stamp_s: f64,
        /// What is wrong.
        reason: String,
    },
    /// The leg-probability model failed or returned something unusable.
    #[error("leg-probability model: {0}")]
    Model(String),
    /// A time stamp that is not finite or goes backwards.
    #[error(
        "tracker: stamp {now_s} s is not after the previous one ({previous_s} s) or not finite"
    )]
    BadStamp {
        /// The stamp of the previous update, seconds.
        previous_s: f64,
        /// The stamp received, seconds.
        now_s: f64,
    },
    /// A detection with a non-finite coordinate.
    #[error("{what} {index} has a non-finite position")]
    NonFiniteDetection {
        /// People or legs.
        what: &'static str,
        /// Index in the input slice.
        index: usize,
    },
}

/// Result of the PeTra pipeline.
pub type Result<T> = std::result::Result<T, PetraError>;

/// Rejects a non-finite or non-positive value of a configuration field.
pub(crate) fn require_positive(field: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(PetraError::InvalidConfig {
            field,
            reason: format!("must be finite and > 0, got {value}"),
        })
    }
}
