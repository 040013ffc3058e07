//! Progress output shared by the experiments.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

/// Progress output of an experiment's stages: timestamped lines and progress bars, both off
/// when quiet (bars also when stderr is not a terminal or `CI` is set).
pub(crate) struct Stage {
    pub(crate) progress: bool,
    pub(crate) started: Instant,
}

impl Stage {
    pub(crate) fn say(&self, msg: &str) {
        if self.progress {
            eprintln!("[{:>6.1} s] {msg}", self.started.elapsed().as_secs_f64());
        }
    }
    pub(crate) fn bar(&self, what: &str) -> ProgressBar {
        if !(self.progress && std::io::stderr().is_terminal() && std::env::var_os("CI").is_none()) {
            return ProgressBar::hidden();
        }
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
        if let Ok(style) =
            ProgressStyle::with_template("{prefix:>12} [{bar:30}] {pos}/{len} {per_sec} eta {eta}")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(what.to_string());
        bar
    }
}
