//! Experiments: end-to-end reproductions of the source studies, each run from
//! `scanbench experiment <name>` and writing its report under a folder the user names.

pub mod pallets;
pub mod petra_bootstrap;
pub(crate) mod stage;
