//! ROS 1 bags (format 2.0): a reader for uncompressed bags and a small writer (one
//! uncompressed chunk, with its index, connection and chunk-info records), plus the ROS 1
//! serialisation of `sensor_msgs/LaserScan` and `nav_msgs/Odometry`.
//!
//! A bag is `#ROSBAG V2.0\n`, then records: `u32` header length, header fields (`u32` length,
//! `name=value`, the `op` field says the record kind), `u32` data length, data. The bag header
//! (op 3) is padded to 4096 bytes and points at the index section; chunks (op 5) hold
//! connection (op 7) and message data (op 2) records.

use super::cdr::DecodeError;
use super::msgs::{Quat, Time};
use anyhow::{Context as _, bail};
use scanbench_types::{LaserScan, Odometry, Pose2, Twist2};
use std::collections::BTreeMap;

/// The magic line of a version 2.0 bag.
pub const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

const OP_MSG_DATA: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_INDEX_DATA: u8 = 0x04;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

/// md5sum of `sensor_msgs/LaserScan` (ROS 1).
pub const LASER_SCAN_MD5: &str = "90c7ef2dc6895d81024acba2ac42f369";
/// md5sum of `nav_msgs/Odometry` (ROS 1).
pub const ODOMETRY_MD5: &str = "cd5e73d190d741a2f92e81eda573aca7";

const HEADER_DEF: &str = "uint32 seq\ntime stamp\nstring frame_id\n";

/// ROS 1 `message_definition` of `sensor_msgs/LaserScan`.
pub fn laser_scan_definition() -> String {
    format!(
        "Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n\
         float32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\n\
         float32[] ranges\nfloat32[] intensities\n\n{}\nMSG: std_msgs/Header\n{HEADER_DEF}",
        super::msgs::SEPARATOR
    )
}

/// A connection: one topic with one message type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagConnection {
    /// Connection id.
    pub id: u32,
    /// Topic.
    pub topic: String,
    /// Message type, `pkg/Type`.
    pub msg_type: String,
    /// md5sum of the definition.
    pub md5sum: String,
    /// Full message definition.
    pub definition: String,
}

/// One message record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagMessage {
    /// Connection id.
    pub conn: u32,
    /// Receive time, nanoseconds.
    pub time_ns: u64,
    /// ROS 1 serialised message.
    pub data: Vec<u8>,
}

/// A bag read into memory.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Bag {
    /// Connections by id.
    pub connections: BTreeMap<u32, BagConnection>,
    /// Messages in file order.
    pub messages: Vec<BagMessage>,
}

/// A little-endian cursor with bounds checks.
struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn new(data: &'a [u8]) -> Self {
        Self { data, pos: 0 }
    }
    fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], DecodeError> {
        super::cdr::take_bytes(self.data, &mut self.pos, n, what)
    }
    fn u32(&mut self, what: &'static str) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().unwrap_or([0; 4])))
    }
    fn f32(&mut self, what: &'static str) -> Result<f32, DecodeError> {
        Ok(f32::from_le_bytes(self.take(4, what)?.try_into().unwrap_or([0; 4])))
    }
    fn f64(&mut self, what: &'static str) -> Result<f64, DecodeError> {
        Ok(f64::from_le_bytes(self.take(8, what)?.try_into().unwrap_or([0; 8])))
    }
    fn string(&mut self, what: &'static str) -> Result<String, DecodeError> {
        let n = self.u32(what)? as usize;
        let at = self.pos;
        let b = self.take(n, what)?;
        String::from_utf8(b.to_vec())
            .map_err(|_| DecodeError::BadString { at, reason: "not UTF-8" })
    }
    fn f32_array(&mut self, what: &'static str) -> Result<Vec<f32>, DecodeError> {
        let n = self.u32(what)? as usize;
        if n.saturating_mul(4) > self.remaining() {
            return Err(DecodeError::Truncated {
                what,
                need: n.saturating_mul(4),
                at: self.pos,
                have: self.remaining(),
            });
        }
        (0..n).map(|_| self.f32(what)).collect()
    }
}

/// The header fields of a record.
type Fields<'a> = BTreeMap<&'a str, &'a [u8]>;

fn parse_fields(header: &[u8]) -> anyhow::Result<Fields<'_>> {
    let mut c = Cursor::new(header);
    let mut out = BTreeMap::new();
    while c.remaining() > 0 {
        let n = c.u32("header field length")? as usize;
        let field = c.take(n, "header field")?;
        let eq = field.iter().position(|&b| b == b'=').context("header field without `=`")?;
        let name = std::str::from_utf8(&field[..eq]).context("header field name not UTF-8")?;
        out.insert(name, &field[eq + 1..]);
    }
    Ok(out)
}

fn field<'a>(f: &Fields<'a>, name: &str) -> anyhow::Result<&'a [u8]> {
    f.get(name).copied().with_context(|| format!("record has no `{name}` field"))
}

fn field_u32(f: &Fields<'_>, name: &str) -> anyhow::Result<u32> {
    let b = field(f, name)?;
    Ok(u32::from_le_bytes(b.try_into().with_context(|| format!("`{name}` is not 4 bytes"))?))
}

fn field_str(f: &Fields<'_>, name: &str) -> anyhow::Result<String> {
    Ok(std::str::from_utf8(field(f, name)?)
        .with_context(|| format!("`{name}` is not UTF-8"))?
        .to_string())
}

fn field_time(f: &Fields<'_>, name: &str) -> anyhow::Result<u64> {
    let b: [u8; 8] =
        field(f, name)?.try_into().with_context(|| format!("`{name}` is not 8 bytes"))?;
    let secs = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let nsecs = u32::from_le_bytes([b[4], b[5], b[6], b[7]]);
    Ok(u64::from(secs) * 1_000_000_000 + u64::from(nsecs))
}

/// One record: its header fields and data.
struct Record<'a> {
    op: u8,
    fields: Fields<'a>,
    data: &'a [u8],
}

fn next_record<'a>(c: &mut Cursor<'a>) -> anyhow::Result<Record<'a>> {
    let at = c.pos;
    let n = c.u32("record header length")? as usize;
    let header = c.take(n, "record header")?;
    let m = c.u32("record data length")? as usize;
    let data = c.take(m, "record data")?;
    let fields = parse_fields(header).with_context(|| format!("record at byte {at}"))?;
    let op = *field(&fields, "op")?.first().with_context(|| format!("empty `op` at byte {at}"))?;
    Ok(Record { op, fields, data })
}

impl Bag {
    /// Parses a whole bag. Chunks must be uncompressed (`bz2` and `lz4` chunks are refused).
    pub fn parse(bytes: &[u8]) -> anyhow::Result<Bag> {
        if !bytes.starts_with(MAGIC) {
            if bytes.starts_with(b"#ROSBAG V") {
                let line = bytes.split(|&b| b == b'\n').next().unwrap_or_default();
                bail!(
                    "unsupported bag version `{}` (only V2.0 is read)",
                    String::from_utf8_lossy(line)
                );
            }
            bail!("not a ROS 1 bag (no `#ROSBAG V2.0` magic)");
        }
        let mut bag = Bag::default();
        let mut c = Cursor::new(&bytes[MAGIC.len()..]);
        let mut seen_header = false;
        while c.remaining() > 0 {
            let at = c.pos + MAGIC.len();
            let rec = next_record(&mut c)
                .with_context(|| format!("reading the record at byte {at} (truncated bag?)"))?;
            match rec.op {
                OP_BAG_HEADER => {
                    seen_header = true;
                }
                OP_CHUNK => {
                    let compression = field_str(&rec.fields, "compression")?;
                    if compression != "none" {
                        bail!(
                            "chunk at byte {at}: unsupported compression `{compression}` (only \
                             uncompressed bags are read; `rosbag decompress` one first)"
                        );
                    }
                    let mut inner = Cursor::new(rec.data);
                    while inner.remaining() > 0 {
                        let r = next_record(&mut inner)
                            .with_context(|| format!("inside the chunk at byte {at}"))?;
                        bag.take_record(&r)?;
                    }
                }
                _ => bag.take_record(&rec)?,
            }
        }
        if !seen_header {
            bail!("bag has no bag header record");
        }
        Ok(bag)
    }

    fn take_record(&mut self, rec: &Record<'_>) -> anyhow::Result<()> {
        match rec.op {
            OP_CONNECTION => {
                let id = field_u32(&rec.fields, "conn")?;
                let f = parse_fields(rec.data).context("connection header")?;
                let conn = BagConnection {
                    id,
                    topic: field_str(&rec.fields, "topic")?,
                    msg_type: field_str(&f, "type")?,
                    md5sum: field_str(&f, "md5sum").unwrap_or_default(),
                    definition: field_str(&f, "message_definition").unwrap_or_default(),
                };
                self.connections.insert(id, conn);
            }
            OP_MSG_DATA => {
                let conn = field_u32(&rec.fields, "conn")?;
                if !self.connections.contains_key(&conn) {
                    bail!("message on connection {conn} before its connection record");
                }
                let time_ns = field_time(&rec.fields, "time")?;
                self.messages.push(BagMessage { conn, time_ns, data: rec.data.to_vec() });
            }
            OP_INDEX_DATA | OP_CHUNK_INFO | OP_BAG_HEADER => {}
            op => bail!("unknown record op {op:#04x}"),
        }
        Ok(())
    }
}

// --- writer ---------------------------------------------------------------------------------

fn put_field(out: &mut Vec<u8>, name: &str, value: &[u8]) {
    out.extend_from_slice(&((name.len() + 1 + value.len()) as u32).to_le_bytes());
    out.extend_from_slice(name.as_bytes());
    out.push(b'=');
    out.extend_from_slice(value);
}

fn put_record(out: &mut Vec<u8>, fields: &[(&str, Vec<u8>)], data: &[u8]) {
    let mut h = Vec::new();
    for (n, v) in fields {
        put_field(&mut h, n, v);
    }
    out.extend_from_slice(&(h.len() as u32).to_le_bytes());
    out.extend_from_slice(&h);
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
}

fn time_bytes(ns: u64) -> Vec<u8> {
    let mut v = ((ns / 1_000_000_000) as u32).to_le_bytes().to_vec();
    v.extend_from_slice(&((ns % 1_000_000_000) as u32).to_le_bytes());
    v
}

/// Writes a bag in memory: every message in one chunk. Meant for test fixtures.
#[derive(Debug, Clone)]
pub struct BagWriter {
    connections: Vec<BagConnection>,
    messages: Vec<BagMessage>,
    compression: String,
}

impl Default for BagWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl BagWriter {
    /// An empty bag.
    pub fn new() -> Self {
        Self { connections: Vec::new(), messages: Vec::new(), compression: "none".into() }
    }

    /// Labels the chunk with another compression (the data stays uncompressed): for testing
    /// that readers refuse it.
    pub fn with_compression_label(mut self, compression: &str) -> Self {
        self.compression = compression.into();
        self
    }

    /// Adds a connection and returns its id.
    pub fn add_connection(&mut self, topic: &str, msg_type: &str, md5: &str, def: &str) -> u32 {
        let id = self.connections.len() as u32;
        self.connections.push(BagConnection {
            id,
            topic: topic.into(),
            msg_type: msg_type.into(),
            md5sum: md5.into(),
            definition: def.into(),
        });
        id
    }

    /// Adds a message on connection `conn` received at `time_ns`.
    pub fn write(&mut self, conn: u32, time_ns: u64, data: Vec<u8>) {
        self.messages.push(BagMessage { conn, time_ns, data });
    }

    fn connection_record(out: &mut Vec<u8>, c: &BagConnection) {
        let mut data = Vec::new();
        put_field(&mut data, "topic", c.topic.as_bytes());
        put_field(&mut data, "type", c.msg_type.as_bytes());
        put_field(&mut data, "md5sum", c.md5sum.as_bytes());
        put_field(&mut data, "message_definition", c.definition.as_bytes());
        put_record(
            out,
            &[
                ("op", vec![OP_CONNECTION]),
                ("conn", c.id.to_le_bytes().to_vec()),
                ("topic", c.topic.as_bytes().to_vec()),
            ],
            &data,
        );
    }

    /// The bag's bytes.
    pub fn finish(&self) -> Vec<u8> {
        // The chunk: connections, then messages; remember each message's offset.
        let mut chunk = Vec::new();
        for c in &self.connections {
            Self::connection_record(&mut chunk, c);
        }
        let mut index: BTreeMap<u32, Vec<(u64, u32)>> = BTreeMap::new();
        for m in &self.messages {
            index.entry(m.conn).or_default().push((m.time_ns, chunk.len() as u32));
            put_record(
                &mut chunk,
                &[
                    ("op", vec![OP_MSG_DATA]),
                    ("conn", m.conn.to_le_bytes().to_vec()),
                    ("time", time_bytes(m.time_ns)),
                ],
                &m.data,
            );
        }
        let mut out = MAGIC.to_vec();
        let header_at = out.len();
        let bag_header = |index_pos: u64| {
            let mut r = Vec::new();
            let fields = [
                ("op", vec![OP_BAG_HEADER]),
                ("index_pos", index_pos.to_le_bytes().to_vec()),
                ("conn_count", (self.connections.len() as u32).to_le_bytes().to_vec()),
                ("chunk_count", 1u32.to_le_bytes().to_vec()),
            ];
            let mut h = Vec::new();
            for (n, v) in &fields {
                put_field(&mut h, n, v);
            }
            // Padded with spaces to 4096 bytes in all.
            let pad = 4096 - 8 - h.len();
            r.extend_from_slice(&(h.len() as u32).to_le_bytes());
            r.extend_from_slice(&h);
            r.extend_from_slice(&(pad as u32).to_le_bytes());
            r.extend(std::iter::repeat_n(b' ', pad));
            r
        };
        out.extend(bag_header(0));
        let chunk_pos = out.len() as u64;
        put_record(
            &mut out,
            &[
                ("op", vec![OP_CHUNK]),
                ("compression", self.compression.as_bytes().to_vec()),
                ("size", (chunk.len() as u32).to_le_bytes().to_vec()),
            ],
            &chunk,
        );
        for (conn, entries) in &index {
            let mut data = Vec::new();
            for (t, off) in entries {
                data.extend(time_bytes(*t));
                data.extend_from_slice(&off.to_le_bytes());
            }
            put_record(
                &mut out,
                &[
                    ("op", vec![OP_INDEX_DATA]),
                    ("ver", 1u32.to_le_bytes().to_vec()),
                    ("conn", conn.to_le_bytes().to_vec()),
                    ("count", (entries.len() as u32).to_le_bytes().to_vec()),
                ],
                &data,
            );
        }
        let index_pos = out.len() as u64;
        for c in &self.connections {
            Self::connection_record(&mut out, c);
        }
        let start = self.messages.iter().map(|m| m.time_ns).min().unwrap_or(0);
        let end = self.messages.iter().map(|m| m.time_ns).max().unwrap_or(0);
        let mut data = Vec::new();
        for (conn, entries) in &index {
            data.extend_from_slice(&conn.to_le_bytes());
            data.extend_from_slice(&(entries.len() as u32).to_le_bytes());
        }
        put_record(
            &mut out,
            &[
                ("op", vec![OP_CHUNK_INFO]),
                ("ver", 1u32.to_le_bytes().to_vec()),
                ("chunk_pos", chunk_pos.to_le_bytes().to_vec()),
                ("start_time", time_bytes(start)),
                ("end_time", time_bytes(end)),
                ("count", (index.len() as u32).to_le_bytes().to_vec()),
            ],
            &data,
        );
        let header = bag_header(index_pos);
        out[header_at..header_at + header.len()].copy_from_slice(&header);
        out
    }
}

// --- ROS 1 serialisation --------------------------------------------------------------------

fn put_ros1_header(out: &mut Vec<u8>, seq: u32, stamp: Time, frame_id: &str) {
    out.extend_from_slice(&seq.to_le_bytes());
    out.extend_from_slice(&(stamp.sec as u32).to_le_bytes());
    out.extend_from_slice(&stamp.nanosec.to_le_bytes());
    out.extend_from_slice(&(frame_id.len() as u32).to_le_bytes());
    out.extend_from_slice(frame_id.as_bytes());
}

/// ROS 1 `sensor_msgs/LaserScan`.
pub fn encode_laser_scan_ros1(scan: &LaserScan, seq: u32, stamp: Time) -> Vec<u8> {
    let mut out = Vec::with_capacity(64 + 4 * (scan.ranges.len() + scan.intensities.len()));
    put_ros1_header(&mut out, seq, stamp, &scan.frame_id);
    for v in [
        scan.angle_min,
        scan.angle_max,
        scan.angle_increment,
        scan.time_increment,
        scan.scan_time,
        scan.range_min,
        scan.range_max,
    ] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for arr in [&scan.ranges, &scan.intensities] {
        out.extend_from_slice(&(arr.len() as u32).to_le_bytes());
        for v in arr.iter() {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// ROS 1 `nav_msgs/Odometry` (zero covariances).
pub fn encode_odometry_ros1(odom: &Odometry, seq: u32, frame: &str, child: &str) -> Vec<u8> {
    let mut out = Vec::with_capacity(700);
    put_ros1_header(&mut out, seq, Time::from_secs(odom.stamp_s), frame);
    out.extend_from_slice(&(child.len() as u32).to_le_bytes());
    out.extend_from_slice(child.as_bytes());
    let q = Quat::from_yaw(odom.pose.yaw_rad);
    let mut f64s = vec![odom.pose.x_m, odom.pose.y_m, 0.0, q.x, q.y, q.z, q.w];
    f64s.extend([0.0; 36]);
    f64s.extend([odom.twist.vx_mps, odom.twist.vy_mps, 0.0, 0.0, 0.0, odom.twist.wz_radps]);
    f64s.extend([0.0; 36]);
    for v in f64s {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

fn ros1_header(c: &mut Cursor<'_>) -> Result<(Time, String), DecodeError> {
    c.u32("header.seq")?;
    let sec = c.u32("header.stamp.secs")?;
    let nanosec = c.u32("header.stamp.nsecs")?;
    let frame = c.string("header.frame_id")?;
    let sec = i32::try_from(sec)
        .map_err(|_| DecodeError::BadValue(format!("stamp {sec} s beyond 2038")))?;
    Ok((Time { sec, nanosec }, frame))
}

/// Decodes a ROS 1 `sensor_msgs/LaserScan`; `stamp_s` is the header stamp in seconds.
pub fn decode_laser_scan_ros1(bytes: &[u8]) -> Result<LaserScan, DecodeError> {
    let mut c = Cursor::new(bytes);
    let (stamp, frame_id) = ros1_header(&mut c)?;
    let mut f = [0f32; 7];
    for v in &mut f {
        *v = c.f32("LaserScan angles and limits")?;
    }
    Ok(LaserScan {
        stamp_s: stamp.to_secs(),
        frame_id,
        angle_min: f[0],
        angle_max: f[1],
        angle_increment: f[2],
        time_increment: f[3],
        scan_time: f[4],
        range_min: f[5],
        range_max: f[6],
        ranges: c.f32_array("ranges")?,
        intensities: c.f32_array("intensities")?,
    })
}

/// Decodes a ROS 1 `nav_msgs/Odometry` into planar odometry.
pub fn decode_odometry_ros1(bytes: &[u8]) -> Result<Odometry, DecodeError> {
    let mut c = Cursor::new(bytes);
    let (stamp, _) = ros1_header(&mut c)?;
    c.string("child_frame_id")?;
    let mut v = [0f64; 85];
    for x in &mut v {
        *x = c.f64("Odometry pose and twist")?;
    }
    let q = Quat { x: v[3], y: v[4], z: v[5], w: v[6] };
    Ok(Odometry {
        stamp_s: stamp.to_secs(),
        pose: Pose2::new(v[0], v[1], q.yaw()),
        twist: Twist2 { vx_mps: v[43], vy_mps: v[44], wz_radps: v[48] },
    })
}
