//! The criterion suite run by `cargo bench` from the workspace root: one module per group
//! (`mod raycast;` …), each exporting `pub fn group(c: &mut Criterion)`, all listed in
//! `criterion_group!` below.

mod cnn;
mod generate;
mod pallet_nets;
mod pallets;
mod petra;
mod raycast;
mod track;
mod world;

use criterion::{Criterion, criterion_group, criterion_main};

// No plots: criterion's plotters backend needs a system font, which CI machines lack (it
// panics with `FontUnavailable`); the numbers are in `target/criterion/*/estimates.json`.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = raycast::group, world::group, generate::group, cnn::group, pallet_nets::group, petra::group,
        pallets::group, track::group
}
criterion_main!(benches);
