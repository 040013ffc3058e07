//! Scans (and odometry) from a ROS 2 MCAP file or a ROS 1 bag, told apart by magic bytes.

use super::bag::{Bag, decode_laser_scan_ros1, decode_odometry_ros1};
use super::mcap::read_messages;
use super::msgs::{decode_laser_scan, decode_odometry};
use anyhow::{Context as _, bail};
use scanbench_types::{LaserScan, Odometry};
use std::collections::BTreeMap;
use std::path::Path;

/// The container format of a recording file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Container {
    /// ROS 2 MCAP (CDR messages).
    Mcap,
    /// ROS 1 bag, format 2.0.
    Bag,
}

impl Container {
    /// The format of `bytes`, from its magic bytes.
    pub fn sniff(bytes: &[u8]) -> anyhow::Result<Container> {
        if bytes.starts_with(::mcap::MAGIC) {
            Ok(Container::Mcap)
        } else if bytes.starts_with(b"#ROSBAG V") {
            Ok(Container::Bag)
        } else {
            let head: Vec<String> = bytes.iter().take(8).map(|b| format!("{b:02x}")).collect();
            bail!(
                "neither an MCAP file nor a ROS 1 bag: starts with [{}] (expected the MCAP magic \
                 89 4d 43 41 50 30 0d 0a or `#ROSBAG V2.0`)",
                head.join(" ")
            )
        }
    }
}

/// Scans and odometry read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Imported {
    /// The container.
    pub container: Container,
    /// The scans in file order, `stamp_s` from their headers.
    pub scans: Vec<LaserScan>,
    /// Log (receive) time of each scan, nanoseconds.
    pub scan_log_ns: Vec<u64>,
    /// Odometry in file order (empty when the odometry topic is absent).
    pub odometry: Vec<Odometry>,
    /// Every topic with its message type.
    pub topics: BTreeMap<String, String>,
}

const LASER_SCAN: [&str; 2] = ["sensor_msgs/msg/LaserScan", "sensor_msgs/LaserScan"];
const ODOMETRY: [&str; 2] = ["nav_msgs/msg/Odometry", "nav_msgs/Odometry"];

fn check_topic(
    topics: &BTreeMap<String, String>,
    topic: &str,
    expected: &[&str; 2],
    container: Container,
) -> anyhow::Result<()> {
    let want = if container == Container::Mcap { expected[0] } else { expected[1] };
    match topics.get(topic) {
        None => {
            let list: Vec<String> = topics.iter().map(|(t, ty)| format!("{t} ({ty})")).collect();
            bail!(
                "no topic {topic} in the file; topics present: {}",
                if list.is_empty() { "none".to_string() } else { list.join(", ") }
            )
        }
        Some(ty) if ty != want => {
            bail!("topic {topic} carries {ty}, not {want}")
        }
        Some(_) => Ok(()),
    }
}

/// Reads the scans on `scan_topic` and, if the file has it with type `nav_msgs/Odometry`, the
/// odometry on `odom_topic` from the MCAP or bag in `bytes`.
pub fn import_bytes(bytes: &[u8], scan_topic: &str, odom_topic: &str) -> anyhow::Result<Imported> {
    let container = Container::sniff(bytes)?;
    let mut out = Imported {
        container,
        scans: Vec::new(),
        scan_log_ns: Vec::new(),
        odometry: Vec::new(),
        topics: BTreeMap::new(),
    };
    match container {
        Container::Mcap => {
            let messages = read_messages(bytes)?;
            for m in &messages {
                out.topics.entry(m.topic.clone()).or_insert_with(|| m.schema.clone());
            }
            check_topic(&out.topics, scan_topic, &LASER_SCAN, container)?;
            let odom = out.topics.get(odom_topic).is_some_and(|t| t == ODOMETRY[0]);
            for (k, m) in messages.iter().enumerate() {
                if (m.topic == scan_topic || (odom && m.topic == odom_topic)) && m.encoding != "cdr"
                {
                    bail!("topic {} is encoded as `{}`, not cdr", m.topic, m.encoding);
                }
                if m.topic == scan_topic {
                    let (_, scan) = decode_laser_scan(&m.data)
                        .with_context(|| format!("decoding message {k} on {scan_topic}"))?;
                    out.scans.push(scan);
                    out.scan_log_ns.push(m.log_ns);
                } else if odom && m.topic == odom_topic {
                    let (_, _, o) = decode_odometry(&m.data)
                        .with_context(|| format!("decoding message {k} on {odom_topic}"))?;
                    out.odometry.push(o);
                }
            }
        }
        Container::Bag => {
            let bag = Bag::parse(bytes)?;
            for c in bag.connections.values() {
                out.topics.entry(c.topic.clone()).or_insert_with(|| c.msg_type.clone());
            }
            check_topic(&out.topics, scan_topic, &LASER_SCAN, container)?;
            let odom = out.topics.get(odom_topic).is_some_and(|t| t == ODOMETRY[1]);
            for (k, m) in bag.messages.iter().enumerate() {
                let topic = bag.connections[&m.conn].topic.as_str();
                if topic == scan_topic {
                    let scan = decode_laser_scan_ros1(&m.data)
                        .with_context(|| format!("decoding bag message {k} on {scan_topic}"))?;
                    out.scans.push(scan);
                    out.scan_log_ns.push(m.time_ns);
                } else if odom && topic == odom_topic {
                    let o = decode_odometry_ros1(&m.data)
                        .with_context(|| format!("decoding bag message {k} on {odom_topic}"))?;
                    out.odometry.push(o);
                }
            }
        }
    }
    Ok(out)
}

/// [`import_bytes`] on the file at `path`.
pub fn import_file(path: &Path, scan_topic: &str, odom_topic: &str) -> anyhow::Result<Imported> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    import_bytes(&bytes, scan_topic, odom_topic)
        .with_context(|| format!("importing {}", path.display()))
}
