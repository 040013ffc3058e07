//! Fitting the ROS ecosystem: recordings to MCAP (ROS 2, CDR) and back, scans from ROS 2 MCAP
//! files and ROS 1 bags, and detection on such recordings.
//!
//! ```text
//! cdr.rs     CdrWriter / CdrReader: little-endian CDR with the 00 01 00 00 header
//! msgs.rs    the messages (Time, Header, LaserScan, Odometry, TFMessage, PointStamped,
//!            Marker, MarkerArray): encoders, decoders, ros2msg schema texts
//! mcap.rs    export a recording to MCAP; write scans + markers; read scans and odometry
//! bag.rs     ROS 1 bag 2.0 reader (uncompressed chunks) and fixture writer, ROS 1 serialisation
//! import.rs  a .mcap or .bag (told apart by magic bytes) -> scans (+ odometry)
//! detect.rs  a detector + PeTra's tracker over imported scans -> CSV (+ MCAP markers)
//! ```
//!
//! Frames follow REP-103 / REP-105: `map` -> `odom` -> `base_link` -> `laser`. Times are the
//! recording's frame times in nanoseconds. Every file is written to a temporary file in the
//! target directory and renamed when complete ([`write_atomically`]).

pub mod bag;
pub mod cdr;
pub mod detect;
pub mod import;
pub mod mcap;
pub mod msgs;

#[cfg(test)]
mod tests;

use anyhow::Context as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The temporary file [`write_atomically`] writes `out` to first.
fn temp_path(out: &Path) -> PathBuf {
    let name = out.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().to_string());
    out.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Writes `out` through `write` into a temporary file beside it, then renames it into place;
/// on any error the temporary file is removed and `out` is left as it was.
pub fn write_atomically<T>(
    out: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> anyhow::Result<T>,
) -> anyhow::Result<T> {
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let tmp = temp_path(out);
    let result: anyhow::Result<T> = (|| {
        let file =
            std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let mut w = std::io::BufWriter::new(file);
        let value = write(&mut w)?;
        w.flush()?;
        w.get_ref().sync_all()?;
        drop(w);
        std::fs::rename(&tmp, out)
            .with_context(|| format!("renaming {} to {}", tmp.display(), out.display()))?;
        Ok(value)
    })();
    if result.is_err() {
        std::fs::remove_file(&tmp).ok();
    }
    result.with_context(|| format!("writing {}", out.display()))
}
