//! scanbench: ties the simulator and the detectors together: labellers, experiments, scoring,
//! KPIs and the `scanbench` command line.

pub mod cli;
pub mod experiment;
mod font;
pub mod generate;
pub mod kpi;
pub mod label;
pub mod perf;
pub mod ros;
pub mod score;
