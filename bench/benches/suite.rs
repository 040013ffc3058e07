//! The criterion suite run by `cargo bench` from the workspace root: one module per group
//! (`mod raycast;` …), each exporting `pub fn group(c: &mut Criterion)`, all listed in
//! `criterion_group!` below.

mod cnn;
mod generate;
mod raycast;

use criterion::{criterion_group, criterion_main};

criterion_group!(benches, raycast::group, cnn::group, generate::group);
criterion_main!(benches);
