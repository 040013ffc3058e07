//! MCAP files (ROS 2 profile): schemas `ros2msg`, messages `cdr`, log times in nanoseconds.

use super::msgs::{
    Header, Marker, Rgba, Time, TransformStamped, Vec3, encode_laser_scan, encode_marker_array,
    encode_odometry, encode_point_stamped, encode_tf, ros2_name, schema_text, secs_to_ns,
};
use super::write_atomically;
use crate::generate::Recording;
use anyhow::{Context as _, bail};
use scanbench_types::{Detection, LaserScan, Track};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;

/// Frame of the map (the simulator's world).
pub const MAP: &str = "map";
/// Odometry frame.
pub const ODOM: &str = "odom";
/// Robot base frame.
pub const BASE_LINK: &str = "base_link";

/// An MCAP writer with one channel per topic, messages numbered per channel.
pub struct McapSink<W: Write + Seek> {
    writer: ::mcap::Writer<W>,
    channels: BTreeMap<String, (u16, u32)>,
}

impl<W: Write + Seek> McapSink<W> {
    /// Starts a ROS 2 MCAP file on `w`.
    pub fn new(w: W) -> anyhow::Result<Self> {
        let writer = ::mcap::WriteOptions::new().profile("ros2").create(w)?;
        Ok(Self { writer, channels: BTreeMap::new() })
    }

    /// Declares `topic` carrying `msg_type` (`pkg/Type`), with its schema.
    pub fn channel(&mut self, topic: &str, msg_type: &str) -> anyhow::Result<()> {
        let text = schema_text(msg_type).with_context(|| format!("no schema for {msg_type}"))?;
        let schema = self.writer.add_schema(&ros2_name(msg_type), "ros2msg", text.as_bytes())?;
        let id = self.writer.add_channel(schema, topic, "cdr", &BTreeMap::new())?;
        self.channels.insert(topic.to_string(), (id, 0));
        Ok(())
    }

    /// Writes one CDR message on `topic` (declared before) at `log_ns`.
    pub fn write(&mut self, topic: &str, log_ns: u64, data: &[u8]) -> anyhow::Result<()> {
        let (id, seq) =
            self.channels.get_mut(topic).with_context(|| format!("topic {topic} not declared"))?;
        let header = ::mcap::records::MessageHeader {
            channel_id: *id,
            sequence: *seq,
            log_time: log_ns,
            publish_time: log_ns,
        };
        *seq += 1;
        self.writer.write_to_known_channel(&header, data)?;
        Ok(())
    }

    /// Writes the summary and footer.
    pub fn finish(mut self) -> anyhow::Result<()> {
        self.writer.finish()?;
        Ok(())
    }
}

/// What an export wrote.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ExportSummary {
    /// Messages per topic.
    pub messages: BTreeMap<String, usize>,
}

const fn rgba(r: f32, g: f32, b: f32, a: f32) -> Rgba {
    Rgba { r, g, b, a }
}

/// Writes `rec` as a ROS 2 MCAP file to `out` (atomically): `/scan`, `/odom`, `/tf`,
/// `/ground_truth/people` and, when the recording has tag readings, `/rtls`.
pub fn export_recording(rec: &Recording, out: &Path) -> anyhow::Result<ExportSummary> {
    write_atomically(out, |w| {
        let mut sink = McapSink::new(w)?;
        let has_rtls = rec.frames.iter().any(|f| !f.rtls.is_empty());
        let mut topics = vec![
            ("/scan", "sensor_msgs/LaserScan"),
            ("/odom", "nav_msgs/Odometry"),
            ("/tf", "tf2_msgs/TFMessage"),
            ("/ground_truth/people", "visualization_msgs/MarkerArray"),
        ];
        if has_rtls {
            topics.push(("/rtls", "geometry_msgs/PointStamped"));
        }
        for (t, ty) in &topics {
            sink.channel(t, ty)?;
        }
        let mut summary = ExportSummary::default();
        let mut count = |t: &str| *summary.messages.entry(t.to_string()).or_default() += 1;
        for f in &rec.frames {
            let t_ns = secs_to_ns(f.stamp_s);
            let stamp = Time::from_ns(t_ns);
            let scan = &f.robot.scan;
            let laser = scan.frame_id.as_str();
            sink.write("/scan", t_ns, &encode_laser_scan(scan, stamp))?;
            count("/scan");
            let odom = &f.robot.odometry;
            sink.write("/odom", t_ns, &encode_odometry(odom, ODOM, BASE_LINK))?;
            count("/odom");
            let base_in_map = f.truth.robot_pose_in_world;
            let odom_in_map = base_in_map.compose(&odom.pose.inverse());
            let laser_in_base = base_in_map.inverse().compose(&f.truth.sensor_pose_in_world);
            let tf = [
                TransformStamped::planar(stamp, MAP, ODOM, &odom_in_map),
                TransformStamped::planar(stamp, ODOM, BASE_LINK, &odom.pose),
                TransformStamped::planar(stamp, BASE_LINK, laser, &laser_in_base),
            ];
            sink.write("/tf", t_ns, &encode_tf(&tf))?;
            count("/tf");
            let header = Header { stamp, frame_id: MAP.into() };
            let mut markers = vec![Marker::delete_all(header.clone())];
            for p in &f.truth.people {
                let id = p.id as i32;
                let d = 2.0 * p.leg_radius_m;
                markers.push(Marker::cylinder(
                    header.clone(),
                    "people",
                    id,
                    (p.center.x, p.center.y),
                    0.45,
                    1.7,
                    rgba(0.1, 0.7, 0.2, 0.35),
                ));
                for (k, leg, c) in [
                    (0, p.left_leg, rgba(0.86, 0.08, 0.24, 0.9)),
                    (1, p.right_leg, rgba(0.0, 0.63, 0.27, 0.9)),
                ] {
                    markers.push(Marker::cylinder(
                        header.clone(),
                        "legs",
                        2 * id + k,
                        (leg.x, leg.y),
                        d,
                        0.8,
                        c,
                    ));
                }
            }
            sink.write("/ground_truth/people", t_ns, &encode_marker_array(&markers))?;
            count("/ground_truth/people");
            if has_rtls {
                for r in &f.rtls {
                    let h = Header { stamp: Time::from_secs(r.stamp_s), frame_id: MAP.into() };
                    let p = Vec3 { x: r.position.x, y: r.position.y, z: 0.0 };
                    sink.write("/rtls", t_ns, &encode_point_stamped(&h, &p))?;
                    count("/rtls");
                }
            }
        }
        sink.finish()?;
        Ok(summary)
    })
}

/// Markers of point detections (spheres) and tracks (cylinders with their id), laser frame.
pub fn detection_markers(
    stamp: Time,
    frame: &str,
    detections: &[Detection],
    tracks: &[Track],
) -> (Vec<Marker>, Vec<Marker>) {
    let header = Header { stamp, frame_id: frame.into() };
    let mut dets = vec![Marker::delete_all(header.clone())];
    for (i, d) in detections.iter().enumerate() {
        let mut m = Marker::cylinder(
            header.clone(),
            "detections",
            i as i32,
            (d.x_m, d.y_m),
            0.3,
            0.1,
            rgba(1.0, 0.5, 0.0, 0.8),
        );
        m.kind = Marker::SPHERE;
        m.scale.z = 0.3;
        dets.push(m);
    }
    let mut trk = vec![Marker::delete_all(header.clone())];
    for t in tracks {
        let id = t.id as i32;
        trk.push(Marker::cylinder(
            header.clone(),
            "tracks",
            id,
            (t.x_m, t.y_m),
            0.4,
            1.2,
            rgba(0.2, 0.4, 1.0, 0.5),
        ));
        let mut label = Marker::cylinder(
            header.clone(),
            "track_ids",
            id,
            (t.x_m, t.y_m),
            0.0,
            1.5,
            rgba(1.0, 1.0, 1.0, 1.0),
        );
        label.kind = Marker::TEXT_VIEW_FACING;
        label.scale = Vec3 { x: 0.0, y: 0.0, z: 0.25 };
        label.pose.position.z = 1.5;
        label.text = format!("{}", t.id);
        trk.push(label);
    }
    (dets, trk)
}

/// One frame of detector output for [`write_detections_mcap`].
#[derive(Debug, Clone, PartialEq)]
pub struct DetectedFrame {
    /// The scan.
    pub scan: LaserScan,
    /// Log time, nanoseconds.
    pub log_ns: u64,
    /// People detected, laser frame.
    pub detections: Vec<Detection>,
    /// Tracks updated in this frame, laser frame.
    pub tracks: Vec<Track>,
    /// The same tracks in the frame the tracker ran in (`odom` when odometry was given, else
    /// the laser frame).
    pub tracks_odom: Vec<Track>,
}

/// Writes scans with detections and tracks as MarkerArrays (`/scan`, `/detections`, `/tracks`).
pub fn write_detections_mcap(frames: &[DetectedFrame], out: &Path) -> anyhow::Result<()> {
    write_atomically(out, |w| {
        let mut sink = McapSink::new(w)?;
        sink.channel("/scan", "sensor_msgs/LaserScan")?;
        sink.channel("/detections", "visualization_msgs/MarkerArray")?;
        sink.channel("/tracks", "visualization_msgs/MarkerArray")?;
        for f in frames {
            let stamp = Time::from_secs(f.scan.stamp_s);
            sink.write("/scan", f.log_ns, &encode_laser_scan(&f.scan, stamp))?;
            let frame = if f.scan.frame_id.is_empty() { "laser" } else { &f.scan.frame_id };
            let (d, t) = detection_markers(stamp, frame, &f.detections, &f.tracks);
            sink.write("/detections", f.log_ns, &encode_marker_array(&d))?;
            sink.write("/tracks", f.log_ns, &encode_marker_array(&t))?;
        }
        sink.finish()
    })
}

/// A message read from an MCAP file: topic, schema name, message encoding, log time, data.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    /// Topic.
    pub topic: String,
    /// Schema name (`sensor_msgs/msg/LaserScan`), empty without a schema.
    pub schema: String,
    /// Message encoding (`cdr`).
    pub encoding: String,
    /// Log time, nanoseconds.
    pub log_ns: u64,
    /// Serialised message.
    pub data: Vec<u8>,
}

/// Every message of an MCAP file in file order (linear read, so a file cut short is an error).
pub fn read_messages(bytes: &[u8]) -> anyhow::Result<Vec<RawMessage>> {
    if !bytes.starts_with(::mcap::MAGIC) {
        bail!("not an MCAP file (no MCAP magic)");
    }
    let stream = ::mcap::MessageStream::new(bytes).context("reading MCAP")?;
    let mut out = Vec::new();
    for m in stream {
        let m = m.with_context(|| {
            format!("reading MCAP message {} (truncated or corrupt file?)", out.len() + 1)
        })?;
        out.push(RawMessage {
            topic: m.channel.topic.clone(),
            schema: m.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
            encoding: m.channel.message_encoding.clone(),
            log_ns: m.log_time,
            data: m.data.into_owned(),
        });
    }
    Ok(out)
}
