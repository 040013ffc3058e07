//! Subcommands of the `scanbench` binary, one module each, so `main.rs` stays a dispatcher.
pub mod experiment;
pub mod generate;
pub mod kpi;
pub mod perf;
pub mod render;
pub mod ros;
pub mod scan;
pub mod score;
