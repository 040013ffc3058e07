//! `scanbench export-mcap` and `scanbench detect`: recordings to ROS 2 MCAP, and a detector run
//! on a real (or exported) recording from an MCAP file or a ROS 1 bag.
//!
//! ```text
//! scanbench export-mcap --recording DIR --out FILE.mcap
//! scanbench detect --bag FILE --topic /scan [--detector baseline|published-petra]
//!                  [--petra-models DIR] --out DIR [--mcap OUT.mcap]
//! ```

use crate::generate::Recording;
use crate::ros::detect::{AnyDetector, DetectorChoice, run_detection, write_csv};
use crate::ros::import::import_file;
use crate::ros::mcap::{export_recording, write_detections_mcap};
use anyhow::Context as _;
use scanbench_types::Pose2;
use std::path::PathBuf;

/// Arguments of `scanbench export-mcap`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Topics (ROS 2 types, CDR, schemas embedded as ros2msg; log time = \
frame time in ns):\n  /scan                 sensor_msgs/msg/LaserScan (frame laser; +inf = no return, \
REP-117)\n  /odom                 nav_msgs/msg/Odometry (odom -> base_link)\n  /tf                   \
tf2_msgs/msg/TFMessage (map -> odom -> base_link -> laser; map -> odom from the true pose)\n  \
/ground_truth/people  visualization_msgs/msg/MarkerArray (body and legs per person, map frame)\n  \
/rtls                 geometry_msgs/msg/PointStamped (tag readings, map frame; if any)\n\
Opens in Foxglove and with `ros2 bag info/play` (MCAP storage). The file is written to a \
temporary name and renamed when complete.\nExample:\n  scanbench generate --recipe corridor_eval \
--out data --frames-per-recording 30\n  scanbench export-mcap --recording data/corridor_eval_0000 \
--out corridor.mcap")]
pub struct ExportMcapArgs {
    /// A recording folder (with `recording.json`), as `scanbench generate` writes them.
    #[arg(long)]
    pub recording: PathBuf,
    /// The MCAP file to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `scanbench export-mcap`.
pub fn run_export(args: ExportMcapArgs) -> anyhow::Result<()> {
    let rec = Recording::load(&args.recording)
        .with_context(|| format!("loading the recording {}", args.recording.display()))?;
    let summary = export_recording(&rec, &args.out)?;
    let topics: Vec<String> = summary.messages.iter().map(|(t, n)| format!("{t} {n}")).collect();
    println!("wrote {} ({})", args.out.display(), topics.join(", "));
    Ok(())
}

/// Arguments of `scanbench detect`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Reads sensor_msgs/LaserScan messages from a ROS 2 MCAP file (CDR) or a \
ROS 1 bag (format 2.0, uncompressed chunks), told apart by their magic bytes, runs the detector \
on each scan and PeTra's constant-velocity Kalman tracker over them, and writes, in the laser \
frame:\n  DIR/detections.csv  frame,time_s,id,x_m,y_m,score  (id: index within the frame)\n  \
DIR/tracks.csv      frame,time_s,id,x_m,y_m,vx_mps,vy_mps\nwith --mcap also an MCAP file with \
/scan, /detections and /tracks (MarkerArray). Nothing is written when the input cannot be \
read. Example:\n  scanbench detect --bag corridor.mcap --topic /scan --out det/ --mcap det.mcap")]
pub struct DetectArgs {
    /// Input recording: a `.mcap` (ROS 2) or a `.bag` (ROS 1), whatever its name ends with.
    #[arg(long)]
    pub bag: PathBuf,
    /// LaserScan topic.
    #[arg(long, default_value = "/scan")]
    pub topic: String,
    /// Odometry topic. When the file has it, the tracker runs in `odom` (tracks of a driving
    /// robot stay put); without it, in the laser frame.
    #[arg(long, default_value = "/odom")]
    pub odom_topic: String,
    /// The laser's mounting on `base_link`, `x,y,yaw` (metres, radians), for tracking in
    /// `odom` (the file's `/tf` is not read).
    #[arg(long, value_parser = super::scan::parse_pose, default_value = "0,0,0", allow_hyphen_values = true)]
    pub laser_in_base: Pose2,
    /// Detector: the geometric leg detector, or PeTra with the published bootstrapping model.
    #[arg(long, value_enum, default_value_t = DetectorChoice::Baseline)]
    pub detector: DetectorChoice,
    /// Folder with the published PeTra models (default: `$SCANBENCH_PETRA_MODELS`, else
    /// `../shared/petra_models` beside the current directory or the checkout).
    #[arg(long)]
    pub petra_models: Option<PathBuf>,
    /// Output folder for `detections.csv` and `tracks.csv`.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the scans with detections and tracks as markers to this MCAP file.
    #[arg(long)]
    pub mcap: Option<PathBuf>,
}

/// Runs `scanbench detect`.
pub fn run_detect(args: DetectArgs) -> anyhow::Result<()> {
    let imported = import_file(&args.bag, &args.topic, &args.odom_topic)?;
    anyhow::ensure!(!imported.scans.is_empty(), "no scans on {}", args.topic);
    let models = args.petra_models.clone().unwrap_or_else(super::experiment::default_models);
    let mut detector = AnyDetector::new(args.detector, &models)?;
    let mut odometry = imported.odometry.clone();
    odometry.sort_by(|a, b| a.stamp_s.total_cmp(&b.stamp_s));
    let frames = run_detection(
        &mut detector,
        &imported.scans,
        &imported.scan_log_ns,
        &odometry,
        args.laser_in_base,
    )?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    write_csv(&frames, &args.out)?;
    if let Some(m) = &args.mcap {
        write_detections_mcap(&frames, m)?;
    }
    let people: usize = frames.iter().map(|f| f.detections.len()).sum();
    let tracks: std::collections::BTreeSet<u64> =
        frames.iter().flat_map(|f| f.tracks.iter().map(|t| t.id)).collect();
    println!(
        "{} scans ({} odometry messages): {people} people detected, {} tracks; wrote {}{}",
        frames.len(),
        imported.odometry.len(),
        tracks.len(),
        args.out.display(),
        args.mcap.as_ref().map_or(String::new(), |m| format!(" and {}", m.display()))
    );
    Ok(())
}
