//! End-to-end tests across crates: one integration-test binary with a module per concern.

mod golden;
mod petra_detector;
mod score;
mod world;
