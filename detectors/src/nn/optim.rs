//! Optimisers over a network's parameters: Adam, AdamW and SGD with (Nesterov) momentum.
//!
//! The update rules are Keras 3's, so a PeTra run here follows the paper's stack:
//! - Adam: `m += (g - m)(1 - β1)`, `v += (g² - v)(1 - β2)`,
//!   `w -= lr · sqrt(1 - β2ᵗ) / (1 - β1ᵗ) · m / (sqrt(v) + ε)`. The bias correction is folded
//!   into the step size, so ε is added to the uncorrected `sqrt(v)` (Keras' form; PyTorch adds
//!   ε to the corrected one). ε defaults to Keras' 1e-7 (PyTorch: 1e-8).
//! - AdamW: first `w -= w · wd · lr` (decoupled weight decay on every parameter, biases too, as
//!   Keras does by default), then the Adam step.
//! - SGD: `v = μ v - lr g`; `w += v`, or with Nesterov `w += μ v - lr g`.
//!
//! State is one `Vec<f32>` per parameter and slot, in the parameters' fixed order, and every
//! update is element-wise, so a step is bit-identical whatever the thread count.
//!
//! ```
//! use scanbench_detectors::nn::{Optimizer, OptimizerConfig, Param};
//! let mut params = vec![Param::new("w", vec![1], vec![2.0])];
//! let mut opt = Optimizer::new(OptimizerConfig::sgd(0.25, 0.0, false), &params).unwrap();
//! params[0].grad[0] = 4.0;
//! opt.step(&mut params).unwrap();
//! assert_eq!(params[0].value[0], 1.0); // 2 - 0.25 * 4
//! ```

use serde::{Deserialize, Serialize};

use super::Param;
use super::train_error::{Result, TrainError};

/// Keras' default Adam ε.
pub const KERAS_EPSILON: f64 = 1e-7;

/// Which optimiser, with its hyper-parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum OptimizerConfig {
    /// Adam (Kingma & Ba), Keras' form.
    Adam {
        /// Step size.
        learning_rate: f64,
        /// First-moment decay (Keras: 0.9).
        beta_1: f64,
        /// Second-moment decay (Keras: 0.999).
        beta_2: f64,
        /// Added to `sqrt(v)` (Keras: 1e-7).
        epsilon: f64,
    },
    /// Adam with decoupled weight decay (Loshchilov & Hutter), Keras' form.
    AdamW {
        /// Step size.
        learning_rate: f64,
        /// First-moment decay (Keras: 0.9).
        beta_1: f64,
        /// Second-moment decay (Keras: 0.999).
        beta_2: f64,
        /// Added to `sqrt(v)` (Keras: 1e-7).
        epsilon: f64,
        /// Decay per unit learning rate (Keras: 0.004).
        weight_decay: f64,
    },
    /// Stochastic gradient descent with optional (Nesterov) momentum, Keras' form.
    Sgd {
        /// Step size.
        learning_rate: f64,
        /// Momentum μ in `[0, 1)`; 0 is plain SGD.
        momentum: f64,
        /// Nesterov's look-ahead form.
        nesterov: bool,
    },
}

impl Default for OptimizerConfig {
    fn default() -> Self {
        Self::petra()
    }
}

impl OptimizerConfig {
    /// PeTra's optimiser: Adam with learning rate 5e-4 and Keras' defaults.
    pub fn petra() -> Self {
        Self::adam(5e-4)
    }
    /// Adam with Keras' defaults (β1 0.9, β2 0.999, ε 1e-7).
    pub fn adam(learning_rate: f64) -> Self {
        Self::Adam { learning_rate, beta_1: 0.9, beta_2: 0.999, epsilon: KERAS_EPSILON }
    }
    /// AdamW with Keras' defaults (β1 0.9, β2 0.999, ε 1e-7, weight decay 0.004).
    pub fn adamw(learning_rate: f64) -> Self {
        let epsilon = KERAS_EPSILON;
        Self::AdamW { learning_rate, beta_1: 0.9, beta_2: 0.999, epsilon, weight_decay: 0.004 }
    }
    /// SGD with momentum `momentum` (0 for none), Nesterov or not.
    pub fn sgd(learning_rate: f64, momentum: f64, nesterov: bool) -> Self {
        Self::Sgd { learning_rate, momentum, nesterov }
    }
    /// The step size.
    pub fn learning_rate(&self) -> f64 {
        match *self {
            Self::Adam { learning_rate, .. }
            | Self::AdamW { learning_rate, .. }
            | Self::Sgd { learning_rate, .. } => learning_rate,
        }
    }

    /// Names of the per-parameter state slots this optimiser keeps, in order.
    pub fn slot_names(&self) -> &'static [&'static str] {
        match *self {
            Self::Adam { .. } | Self::AdamW { .. } => &["m", "v"],
            Self::Sgd { momentum, .. } if momentum > 0.0 => &["velocity"],
            Self::Sgd { .. } => &[],
        }
    }

    /// Rejects hyper-parameters outside their ranges (and NaN).
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, reason: &str, v: f64| {
            Err(TrainError::InvalidConfig { field, reason: format!("{reason}, got {v}") })
        };
        let lr = self.learning_rate();
        if !(lr.is_finite() && lr >= 0.0) {
            return bad("optimizer.learning_rate", "must be finite and >= 0", lr);
        }
        match *self {
            Self::Adam { beta_1, beta_2, epsilon, .. }
            | Self::AdamW { beta_1, beta_2, epsilon, .. } => {
                if !(0.0..1.0).contains(&beta_1) {
                    return bad("optimizer.beta_1", "must be in [0, 1)", beta_1);
                }
                if !(0.0..1.0).contains(&beta_2) {
                    return bad("optimizer.beta_2", "must be in [0, 1)", beta_2);
                }
                if !(epsilon.is_finite() && epsilon > 0.0) {
                    return bad("optimizer.epsilon", "must be finite and > 0", epsilon);
                }
                if let Self::AdamW { weight_decay, .. } = *self
                    && !(weight_decay.is_finite() && weight_decay >= 0.0)
                {
                    return bad("optimizer.weight_decay", "must be finite and >= 0", weight_decay);
                }
            }
            Self::Sgd { momentum, .. } => {
                if !(0.0..1.0).contains(&momentum) {
                    return bad("optimizer.momentum", "must be in [0, 1)", momentum);
                }
            }
        }
        Ok(())
    }
}

/// An optimiser with its state: `slots[s][p]` is slot `s` (e.g. Adam's `m`) of parameter `p`.
#[derive(Debug, Clone, PartialEq)]
pub struct Optimizer {
    config: OptimizerConfig,
    iterations: u64,
    pub(crate) slots: Vec<Vec<Vec<f32>>>,
}

impl Optimizer {
    /// A fresh optimiser (zero state) for these parameters.
    pub fn new(config: OptimizerConfig, params: &[Param]) -> Result<Self> {
        config.validate()?;
        let slot = || params.iter().map(|p| vec![0.0; p.len()]).collect();
        let slots = config.slot_names().iter().map(|_| slot()).collect();
        Ok(Self { config, iterations: 0, slots })
    }

    /// The configuration.
    pub fn config(&self) -> &OptimizerConfig {
        &self.config
    }

    /// Steps taken so far (Keras' `iterations`; Adam's bias correction uses it).
    pub fn iterations(&self) -> u64 {
        self.iterations
    }

    pub(crate) fn set_iterations(&mut self, iterations: u64) {
        self.iterations = iterations;
    }

    /// Changes the step size (for a schedule); the rest of the state is kept.
    pub fn set_learning_rate(&mut self, learning_rate: f64) -> Result<()> {
        let mut config = self.config;
        match &mut config {
            OptimizerConfig::Adam { learning_rate: lr, .. }
            | OptimizerConfig::AdamW { learning_rate: lr, .. }
            | OptimizerConfig::Sgd { learning_rate: lr, .. } => *lr = learning_rate,
        }
        config.validate()?;
        self.config = config;
        Ok(())
    }

    /// One update of every parameter from its `grad`. Checks first that the parameters match
    /// the state and every gradient is finite; on error nothing is changed.
    pub fn step(&mut self, params: &mut [Param]) -> Result<()> {
        self.check(params)?;
        self.iterations += 1;
        let t = self.iterations as f64;
        match self.config {
            OptimizerConfig::Adam { learning_rate, beta_1, beta_2, epsilon } => {
                self.adam(params, learning_rate, beta_1, beta_2, epsilon, t);
            }
            OptimizerConfig::AdamW { learning_rate, beta_1, beta_2, epsilon, weight_decay } => {
                let decay = (weight_decay * learning_rate) as f32;
                for p in params.iter_mut() {
                    p.value.iter_mut().for_each(|w| *w -= *w * decay);
                }
                self.adam(params, learning_rate, beta_1, beta_2, epsilon, t);
            }
            OptimizerConfig::Sgd { learning_rate, momentum, nesterov } => {
                let lr = learning_rate as f32;
                if momentum > 0.0 {
                    let mu = momentum as f32;
                    for (p, vel) in params.iter_mut().zip(&mut self.slots[0]) {
                        for ((w, &g), v) in p.value.iter_mut().zip(&p.grad).zip(vel.iter_mut()) {
                            *v = mu * *v - lr * g;
                            *w += if nesterov { mu * *v - lr * g } else { *v };
                        }
                    }
                } else {
                    for p in params.iter_mut() {
                        p.value.iter_mut().zip(&p.grad).for_each(|(w, &g)| *w -= lr * g);
                    }
                }
            }
        }
        Ok(())
    }

    fn adam(&mut self, params: &mut [Param], lr: f64, b1: f64, b2: f64, eps: f64, t: f64) {
        let alpha = (lr * (1.0 - b2.powf(t)).sqrt() / (1.0 - b1.powf(t))) as f32;
        let (one_b1, one_b2, eps) = ((1.0 - b1) as f32, (1.0 - b2) as f32, eps as f32);
        let (ms, vs) = self.slots.split_at_mut(1);
        for ((p, m), v) in params.iter_mut().zip(&mut ms[0]).zip(&mut vs[0]) {
            let state = m.iter_mut().zip(v.iter_mut());
            for ((w, &g), (m, v)) in p.value.iter_mut().zip(&p.grad).zip(state) {
                *m += (g - *m) * one_b1;
                *v += (g * g - *v) * one_b2;
                *w -= *m * alpha / (v.sqrt() + eps);
            }
        }
    }

    fn check(&self, params: &[Param]) -> Result<()> {
        if let Some(p) = params.iter().find(|p| p.grad.len() != p.len()) {
            return Err(TrainError::ShapeMismatch {
                what: "optimizer: gradient vs value length",
                expected: vec![p.len()],
                found: vec![p.grad.len()],
            });
        }
        for slot in &self.slots {
            if slot.len() != params.len() {
                return Err(TrainError::ShapeMismatch {
                    what: "optimizer: number of parameters",
                    expected: vec![slot.len()],
                    found: vec![params.len()],
                });
            }
            for (state, p) in slot.iter().zip(params) {
                if state.len() != p.len() {
                    return Err(TrainError::ShapeMismatch {
                        what: "optimizer: state vs parameter length",
                        expected: vec![state.len()],
                        found: vec![p.len()],
                    });
                }
            }
        }
        if let Some(p) = params.iter().find(|p| p.grad.iter().any(|g| !g.is_finite())) {
            return Err(TrainError::NonFinite { what: format!("gradient of {}", p.name) });
        }
        Ok(())
    }
}

#[cfg(test)]
#[path = "optim_tests.rs"]
mod tests;
