//! Ray-caster tests: analytic cases, property tests against the exact f64 reference, and the
//! rapier comparison on the builtin scenes.

mod analytic;
mod props;
mod rapier;
mod scenes;
