//! Synthetic datasets: recordings of a [`Recipe`](scanbench_sim::scenario::recipe::Recipe)
//! written as CSV with a manifest of sha256 digests, read back by [`Recording::load`].
//!
//! # Layout
//!
//! ```text
//! DIR/manifest.json                 recipe, seed, sizes, versions, per-recording digests
//! DIR/<recipe>_0000/recording.json  scenario, scan header, per-file sha256 (written last)
//!                  /scans.csv       frame,stamp_s,r0..rN-1      measured ranges (robot side)
//!                  /odometry.csv    frame,stamp_s,x_m,y_m,yaw_rad,vx_mps,vy_mps,wz_radps
//!                  /labels.csv      frame,l0..lN-1  per-beam hit: 0 nothing, W wall,
//!                                   F furniture, L<id>/R<id> left/right leg, P<id>, O<id>
//!                  /truth_ranges.csv frame,t0..tN-1 exact ranges
//!                  /robot_truth.csv frame,x_m,y_m,yaw_rad,sensor_x_m,sensor_y_m,sensor_yaw_rad
//!                  /people.csv      frame,id,x_m,y_m,vx_mps,vy_mps,left_x_m,left_y_m,
//!                                   right_x_m,right_y_m,leg_radius_m
//!                  /pallets.csv     frame,id,x_m,y_m,yaw_rad,c0x..c3y (footprint),height_m
//!                  /rtls.csv        frame,stamp_s,tag_id,person,x_m,y_m
//! ```
//!
//! Numbers are written in Rust's shortest round-trip form (`inf` for no return), so loading
//! gives back the exact values. A recording is written into `DIR/.tmp-<name>` and renamed when
//! complete; the manifest is written last (also via a rename).

mod dataset;
mod load;
mod render;
mod write;

pub use dataset::{GenerateOptions, Manifest, ManifestEntry, Shard, ShardInfo, generate, merge};
pub use load::{LoadError, Recording};
pub use render::render_strip;
pub use write::{RecordingMeta, label_code, write_recording};

/// Format tag of `manifest.json` and `recording.json`.
pub const FORMAT: &str = "scanbench-dataset/1";

/// The data files of a recording, in the order they are listed.
pub const FILES: &[&str] = &[
    "scans.csv",
    "odometry.csv",
    "labels.csv",
    "truth_ranges.csv",
    "robot_truth.csv",
    "people.csv",
    "pallets.csv",
    "rtls.csv",
];

#[cfg(test)]
mod tests;
