//! The criterion suite run by `cargo bench` from the workspace root: one module per group
//! (`mod raycast;` …), each exporting `pub fn group(c: &mut Criterion)`, all listed in
//! `criterion_group!` below.

fn main() {
    // Groups are registered here as their modules land.
}
