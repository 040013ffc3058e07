//! The LIDAR noise model. Every term is an `Option` (or a flag): `None` switches it off.
//!
//! Applied per beam, in this order, to the exact range of the first hit:
//! 1. **mixed pixels** ([`MixedPixelConfig`]): a beam next to a depth edge (its exact range and
//!    a neighbour's differ by more than `min_jump_m`, both finite) returns, with probability
//!    `probability`, a range drawn uniformly between the two: the beam's footprint straddled the
//!    edge and the receiver averaged fore- and background;
//! 2. **dropouts** ([`DropoutConfig`]): the return is lost with probability
//!    `scale · material.dropout_probability(|cos θ|) + dark_range_gain · (1 - reflectivity) ·
//!    (r / range_max)²` (see [`crate::scene::Material::dropout_probability`]); a lost return reads
//!    `+inf` (REP-117 "no return"), or `NaN` ("invalid", an error code) for a `nan_fraction` of
//!    them;
//! 3. **range noise** ([`RangeSigma`]): additive Gaussian with a range-dependent σ;
//! 4. **quantisation** (`quantise`): rounding to the nearest multiple of the sensor's
//!    `quantisation_m` (the S3000 reports whole centimetres, the Hokuyos millimetres);
//! 5. **REP-117 limits** (always): below `range_min` → `-inf`, above `range_max` → `+inf`.
//!
//! Datasheet accuracies like the URG-04LX's "±30 mm up to 1 m, ±3 % beyond" are read as
//! ±3σ bounds (99.7 % of readings inside), so σ = 10 mm up to 1 m and 1 % of the range beyond.

use serde::{Deserialize, Serialize};

/// Range-dependent Gaussian range noise: σ(r) = `near_sigma_m` for r ≤ `near_limit_m`, else
/// `far_sigma_m + far_sigma_fraction · r`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSigma {
    /// σ up to `near_limit_m`, metres.
    pub near_sigma_m: f64,
    /// Where the far regime starts, metres.
    pub near_limit_m: f64,
    /// Constant part of σ beyond `near_limit_m`, metres.
    #[serde(default)]
    pub far_sigma_m: f64,
    /// Proportional part of σ beyond `near_limit_m` (0.01 = 1 % of the range).
    #[serde(default)]
    pub far_sigma_fraction: f64,
}

impl RangeSigma {
    /// σ at range `r_m`, metres.
    pub fn sigma_m(&self, r_m: f64) -> f64 {
        if r_m <= self.near_limit_m {
            self.near_sigma_m
        } else {
            self.far_sigma_m + self.far_sigma_fraction * r_m
        }
    }
}

/// Lost returns (see the module docs for the probability).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DropoutConfig {
    /// Multiplies the material's dropout probability (1 = as the scene says).
    pub scale: f64,
    /// Extra dropout probability of a black surface at maximum range.
    #[serde(default)]
    pub dark_range_gain: f64,
    /// Fraction of lost returns reported as `NaN` (invalid) rather than `+inf` (no return).
    #[serde(default)]
    pub nan_fraction: f64,
}

/// Mixed pixels at depth edges.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MixedPixelConfig {
    /// Probability that a beam next to a depth edge returns a mixed range.
    pub probability: f64,
    /// Smallest range difference to a neighbouring beam that counts as an edge, metres.
    pub min_jump_m: f64,
}

/// All noise terms; `NoiseConfig::off()` gives exact ranges (only REP-117 limits applied).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// Gaussian range noise.
    #[serde(default)]
    pub range_sigma: Option<RangeSigma>,
    /// Round ranges to the sensor's `quantisation_m`.
    #[serde(default)]
    pub quantise: bool,
    /// Lost returns.
    #[serde(default)]
    pub dropout: Option<DropoutConfig>,
    /// Mixed pixels at depth edges.
    #[serde(default)]
    pub mixed_pixel: Option<MixedPixelConfig>,
}

impl NoiseConfig {
    /// Every term off.
    pub const fn off() -> Self {
        Self { range_sigma: None, quantise: false, dropout: None, mixed_pixel: None }
    }

    /// Whether any random term is on (quantisation is deterministic).
    pub fn is_random(&self) -> bool {
        self.range_sigma.is_some() || self.dropout.is_some() || self.mixed_pixel.is_some()
    }

    /// Checks every parameter; `Err((field, reason))`.
    pub(crate) fn check(&self) -> Result<(), (String, String)> {
        fn nonneg(field: &str, v: f64) -> Result<(), (String, String)> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err((field.to_string(), format!("{v} must be finite and >= 0")))
            }
        }
        fn prob(field: &str, v: f64) -> Result<(), (String, String)> {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err((field.to_string(), format!("{v} is not a probability in 0..1")))
            }
        }
        if let Some(s) = &self.range_sigma {
            nonneg("noise.range_sigma.near_sigma_m", s.near_sigma_m)?;
            nonneg("noise.range_sigma.near_limit_m", s.near_limit_m)?;
            nonneg("noise.range_sigma.far_sigma_m", s.far_sigma_m)?;
            nonneg("noise.range_sigma.far_sigma_fraction", s.far_sigma_fraction)?;
        }
        if let Some(d) = &self.dropout {
            nonneg("noise.dropout.scale", d.scale)?;
            nonneg("noise.dropout.dark_range_gain", d.dark_range_gain)?;
            prob("noise.dropout.nan_fraction", d.nan_fraction)?;
        }
        if let Some(m) = &self.mixed_pixel {
            prob("noise.mixed_pixel.probability", m.probability)?;
            nonneg("noise.mixed_pixel.min_jump_m", m.min_jump_m)?;
        }
        Ok(())
    }
}
