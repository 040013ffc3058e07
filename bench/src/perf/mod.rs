//! Performance reports: `scanbench perf scaling` (how cost grows with size) and
//! `scanbench perf report` (the latest criterion run as a table).

pub mod report;
pub mod scaling;
