//! The ROS 2 messages scanbench writes and reads, their CDR encoders and decoders, and their
//! `ros2msg` schema texts (main definition, then every dependency after a separator line and a
//! `MSG: pkg/Type` header, as `ros2 bag` embeds them in MCAP).

use super::cdr::{CdrReader, CdrWriter, DecodeError};
use scanbench_types::{LaserScan, Odometry, Pose2, Twist2};

/// `builtin_interfaces/Time` (also the layout of `builtin_interfaces/Duration`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `< 1e9`.
    pub nanosec: u32,
}

impl Time {
    /// From nanoseconds since the epoch (of the recording).
    pub fn from_ns(ns: u64) -> Self {
        Self { sec: (ns / 1_000_000_000) as i32, nanosec: (ns % 1_000_000_000) as u32 }
    }
    /// From seconds (negative and non-finite values clamp to 0).
    pub fn from_secs(s: f64) -> Self {
        Self::from_ns(secs_to_ns(s))
    }
    /// Nanoseconds (negative seconds clamp to 0).
    pub fn to_ns(self) -> u64 {
        (self.sec.max(0) as u64) * 1_000_000_000 + u64::from(self.nanosec)
    }
    /// Seconds.
    pub fn to_secs(self) -> f64 {
        ns_to_secs(self.to_ns())
    }
}

/// Seconds to nanoseconds, rounded; negative and non-finite values give 0.
pub fn secs_to_ns(s: f64) -> u64 {
    if s.is_finite() && s > 0.0 { (s * 1e9).round() as u64 } else { 0 }
}

/// Nanoseconds to seconds.
pub fn ns_to_secs(ns: u64) -> f64 {
    ns as f64 / 1e9
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Header {
    /// Stamp.
    pub stamp: Time,
    /// Frame id.
    pub frame_id: String,
}

/// `geometry_msgs/Point` / `Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quat {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quat {
    /// A rotation by `yaw` about z.
    pub fn from_yaw(yaw: f64) -> Self {
        let h = 0.5 * yaw;
        Self { x: 0.0, y: 0.0, z: h.sin(), w: h.cos() }
    }
    /// The rotation's yaw (about z).
    pub fn yaw(&self) -> f64 {
        (2.0 * (self.w * self.z + self.x * self.y))
            .atan2(1.0 - 2.0 * (self.y * self.y + self.z * self.z))
    }
}

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose3 {
    /// Position.
    pub position: Vec3,
    /// Orientation.
    pub orientation: Quat,
}

impl Pose3 {
    /// A planar pose at height 0.
    pub fn planar(p: &Pose2) -> Self {
        Self {
            position: Vec3 { x: p.x_m, y: p.y_m, z: 0.0 },
            orientation: Quat::from_yaw(p.yaw_rad),
        }
    }
    /// The planar part.
    pub fn to_pose2(&self) -> Pose2 {
        Pose2::new(self.position.x, self.position.y, self.orientation.yaw())
    }
}

/// `geometry_msgs/TransformStamped`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformStamped {
    /// Header (parent frame).
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// Child in parent.
    pub translation: Vec3,
    /// Child in parent.
    pub rotation: Quat,
}

impl TransformStamped {
    /// `child` at planar pose `pose` in `parent`.
    pub fn planar(stamp: Time, parent: &str, child: &str, pose: &Pose2) -> Self {
        let p = Pose3::planar(pose);
        Self {
            header: Header { stamp, frame_id: parent.into() },
            child_frame_id: child.into(),
            translation: p.position,
            rotation: p.orientation,
        }
    }
}

/// `std_msgs/ColorRGBA`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rgba {
    /// Red, 0..1.
    pub r: f32,
    /// Green, 0..1.
    pub g: f32,
    /// Blue, 0..1.
    pub b: f32,
    /// Alpha, 0..1.
    pub a: f32,
}

/// `visualization_msgs/Marker` (the fields scanbench sets; texture, UV coordinates and mesh
/// file are written empty).
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Header.
    pub header: Header,
    /// Namespace.
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// Shape ([`Marker::CYLINDER`], ...).
    pub kind: i32,
    /// [`Marker::ADD`], [`Marker::DELETE`], [`Marker::DELETEALL`].
    pub action: i32,
    /// Pose.
    pub pose: Pose3,
    /// Size, metres.
    pub scale: Vec3,
    /// Colour.
    pub color: Rgba,
    /// Lifetime (0: forever).
    pub lifetime: Time,
    /// Text (for [`Marker::TEXT_VIEW_FACING`]).
    pub text: String,
}

impl Marker {
    /// Arrow.
    pub const ARROW: i32 = 0;
    /// Cylinder.
    pub const CYLINDER: i32 = 3;
    /// Sphere.
    pub const SPHERE: i32 = 2;
    /// Text facing the viewer.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// Add or modify.
    pub const ADD: i32 = 0;
    /// Delete one.
    pub const DELETE: i32 = 2;
    /// Delete every marker (of the namespace, in some viewers: of all).
    pub const DELETEALL: i32 = 3;

    /// A marker that deletes all earlier ones.
    pub fn delete_all(header: Header) -> Self {
        Self {
            header,
            ns: String::new(),
            id: 0,
            kind: Self::ARROW,
            action: Self::DELETEALL,
            pose: Pose3::planar(&Pose2::default()),
            scale: Vec3 { x: 1.0, y: 1.0, z: 1.0 },
            color: Rgba { r: 0.0, g: 0.0, b: 0.0, a: 0.0 },
            lifetime: Time::default(),
            text: String::new(),
        }
    }

    /// An upright cylinder of `diameter_m` and `height_m` standing on the floor at `(x, y)`.
    pub fn cylinder(
        header: Header,
        ns: &str,
        id: i32,
        (x, y): (f64, f64),
        diameter_m: f64,
        height_m: f64,
        color: Rgba,
    ) -> Self {
        Self {
            header,
            ns: ns.into(),
            id,
            kind: Self::CYLINDER,
            action: Self::ADD,
            pose: Pose3 {
                position: Vec3 { x, y, z: 0.5 * height_m },
                orientation: Quat::from_yaw(0.0),
            },
            scale: Vec3 { x: diameter_m, y: diameter_m, z: height_m },
            color,
            lifetime: Time::default(),
            text: String::new(),
        }
    }
}

// --- encoders -------------------------------------------------------------------------------

/// `builtin_interfaces/Time`.
pub fn put_time(w: &mut CdrWriter, t: Time) {
    w.i32(t.sec);
    w.u32(t.nanosec);
}

/// `std_msgs/Header`.
pub fn put_header(w: &mut CdrWriter, h: &Header) {
    put_time(w, h.stamp);
    w.string(&h.frame_id);
}

fn put_vec3(w: &mut CdrWriter, v: &Vec3) {
    w.f64(v.x);
    w.f64(v.y);
    w.f64(v.z);
}

fn put_quat(w: &mut CdrWriter, q: &Quat) {
    for v in [q.x, q.y, q.z, q.w] {
        w.f64(v);
    }
}

fn put_pose(w: &mut CdrWriter, p: &Pose3) {
    put_vec3(w, &p.position);
    put_quat(w, &p.orientation);
}

fn put_rgba(w: &mut CdrWriter, c: &Rgba) {
    for v in [c.r, c.g, c.b, c.a] {
        w.f32(v);
    }
}

/// `sensor_msgs/LaserScan` with header `(stamp, scan.frame_id)`.
pub fn encode_laser_scan(scan: &LaserScan, stamp: Time) -> Vec<u8> {
    let mut w = CdrWriter::new();
    put_header(&mut w, &Header { stamp, frame_id: scan.frame_id.clone() });
    for v in [
        scan.angle_min,
        scan.angle_max,
        scan.angle_increment,
        scan.time_increment,
        scan.scan_time,
        scan.range_min,
        scan.range_max,
    ] {
        w.f32(v);
    }
    w.f32_seq(&scan.ranges);
    w.f32_seq(&scan.intensities);
    w.into_bytes()
}

/// `nav_msgs/Odometry` of `odom` (`frame` → `child`), zero covariances.
pub fn encode_odometry(odom: &Odometry, frame: &str, child: &str) -> Vec<u8> {
    let mut w = CdrWriter::new();
    put_header(&mut w, &Header { stamp: Time::from_secs(odom.stamp_s), frame_id: frame.into() });
    w.string(child);
    put_pose(&mut w, &Pose3::planar(&odom.pose));
    for _ in 0..36 {
        w.f64(0.0);
    }
    put_vec3(&mut w, &Vec3 { x: odom.twist.vx_mps, y: odom.twist.vy_mps, z: 0.0 });
    put_vec3(&mut w, &Vec3 { x: 0.0, y: 0.0, z: odom.twist.wz_radps });
    for _ in 0..36 {
        w.f64(0.0);
    }
    w.into_bytes()
}

fn put_transform(w: &mut CdrWriter, t: &TransformStamped) {
    put_header(w, &t.header);
    w.string(&t.child_frame_id);
    put_vec3(w, &t.translation);
    put_quat(w, &t.rotation);
}

/// `geometry_msgs/TransformStamped`.
pub fn encode_transform(t: &TransformStamped) -> Vec<u8> {
    let mut w = CdrWriter::new();
    put_transform(&mut w, t);
    w.into_bytes()
}

/// `tf2_msgs/TFMessage`.
pub fn encode_tf(transforms: &[TransformStamped]) -> Vec<u8> {
    let mut w = CdrWriter::new();
    w.len(transforms.len());
    for t in transforms {
        put_transform(&mut w, t);
    }
    w.into_bytes()
}

/// `geometry_msgs/PointStamped`.
pub fn encode_point_stamped(header: &Header, p: &Vec3) -> Vec<u8> {
    let mut w = CdrWriter::new();
    put_header(&mut w, header);
    put_vec3(&mut w, p);
    w.into_bytes()
}

fn put_marker(w: &mut CdrWriter, m: &Marker) {
    put_header(w, &m.header);
    w.string(&m.ns);
    w.i32(m.id);
    w.i32(m.kind);
    w.i32(m.action);
    put_pose(w, &m.pose);
    put_vec3(w, &m.scale);
    put_rgba(w, &m.color);
    put_time(w, m.lifetime);
    w.bool(false); // frame_locked
    w.len(0); // points
    w.len(0); // colors
    w.string(""); // texture_resource
    put_header(w, &Header::default()); // texture: sensor_msgs/CompressedImage
    w.string("");
    w.u8_seq(&[]);
    w.len(0); // uv_coordinates
    w.string(&m.text);
    w.string(""); // mesh_resource
    w.string(""); // mesh_file: filename, data
    w.u8_seq(&[]);
    w.bool(false); // mesh_use_embedded_materials
}

/// `visualization_msgs/Marker`.
pub fn encode_marker(m: &Marker) -> Vec<u8> {
    let mut w = CdrWriter::new();
    put_marker(&mut w, m);
    w.into_bytes()
}

/// `visualization_msgs/MarkerArray`.
pub fn encode_marker_array(markers: &[Marker]) -> Vec<u8> {
    let mut w = CdrWriter::new();
    w.len(markers.len());
    for m in markers {
        put_marker(&mut w, m);
    }
    w.into_bytes()
}

// --- decoders -------------------------------------------------------------------------------

fn get_time(r: &mut CdrReader<'_>) -> Result<Time, DecodeError> {
    Ok(Time { sec: r.i32("stamp.sec")?, nanosec: r.u32("stamp.nanosec")? })
}

fn get_header(r: &mut CdrReader<'_>) -> Result<Header, DecodeError> {
    Ok(Header { stamp: get_time(r)?, frame_id: r.string("header.frame_id")? })
}

fn get_vec3(r: &mut CdrReader<'_>, what: &'static str) -> Result<Vec3, DecodeError> {
    Ok(Vec3 { x: r.f64(what)?, y: r.f64(what)?, z: r.f64(what)? })
}

/// Decodes a CDR `sensor_msgs/LaserScan`; the scan's `stamp_s` is the header stamp in seconds.
pub fn decode_laser_scan(bytes: &[u8]) -> Result<(Header, LaserScan), DecodeError> {
    let mut r = CdrReader::new(bytes)?;
    let header = get_header(&mut r)?;
    let mut f = [0f32; 7];
    for v in &mut f {
        *v = r.f32("LaserScan angles and limits")?;
    }
    let ranges = r.f32_seq("ranges")?;
    let intensities = r.f32_seq("intensities")?;
    let scan = LaserScan {
        stamp_s: header.stamp.to_secs(),
        frame_id: header.frame_id.clone(),
        angle_min: f[0],
        angle_max: f[1],
        angle_increment: f[2],
        time_increment: f[3],
        scan_time: f[4],
        range_min: f[5],
        range_max: f[6],
        ranges,
        intensities,
    };
    Ok((header, scan))
}

/// Decodes a CDR `nav_msgs/Odometry` into the planar odometry, its header and child frame.
pub fn decode_odometry(bytes: &[u8]) -> Result<(Header, String, Odometry), DecodeError> {
    let mut r = CdrReader::new(bytes)?;
    let header = get_header(&mut r)?;
    let child = r.string("child_frame_id")?;
    let position = get_vec3(&mut r, "pose.position")?;
    let orientation = Quat {
        x: r.f64("pose.orientation")?,
        y: r.f64("pose.orientation")?,
        z: r.f64("pose.orientation")?,
        w: r.f64("pose.orientation")?,
    };
    for _ in 0..36 {
        r.f64("pose.covariance")?;
    }
    let linear = get_vec3(&mut r, "twist.linear")?;
    let angular = get_vec3(&mut r, "twist.angular")?;
    for _ in 0..36 {
        r.f64("twist.covariance")?;
    }
    let odom = Odometry {
        stamp_s: header.stamp.to_secs(),
        pose: Pose3 { position, orientation }.to_pose2(),
        twist: Twist2 { vx_mps: linear.x, vy_mps: linear.y, wz_radps: angular.z },
    };
    Ok((header, child, odom))
}

// --- schemas --------------------------------------------------------------------------------

/// `(pkg/Type, definition, dependencies)` of every message used here (ROS 2 Humble and later).
const DEFINITIONS: &[(&str, &str, &[&str])] = &[
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n", &[]),
    ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n", &[]),
    (
        "std_msgs/Header",
        "builtin_interfaces/Time stamp\nstring frame_id\n",
        &["builtin_interfaces/Time"],
    ),
    ("std_msgs/ColorRGBA", "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n", &[]),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n", &[]),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n", &[]),
    ("geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n", &[]),
    (
        "geometry_msgs/Pose",
        "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
        &["geometry_msgs/Point", "geometry_msgs/Quaternion"],
    ),
    (
        "geometry_msgs/PoseWithCovariance",
        "geometry_msgs/Pose pose\nfloat64[36] covariance\n",
        &["geometry_msgs/Pose"],
    ),
    (
        "geometry_msgs/Twist",
        "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
        &["geometry_msgs/Vector3"],
    ),
    (
        "geometry_msgs/TwistWithCovariance",
        "geometry_msgs/Twist twist\nfloat64[36] covariance\n",
        &["geometry_msgs/Twist"],
    ),
    (
        "geometry_msgs/Transform",
        "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
        &["geometry_msgs/Vector3", "geometry_msgs/Quaternion"],
    ),
    (
        "geometry_msgs/TransformStamped",
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
        &["std_msgs/Header", "geometry_msgs/Transform"],
    ),
    (
        "geometry_msgs/PointStamped",
        "std_msgs/Header header\ngeometry_msgs/Point point\n",
        &["std_msgs/Header", "geometry_msgs/Point"],
    ),
    (
        "tf2_msgs/TFMessage",
        "geometry_msgs/TransformStamped[] transforms\n",
        &["geometry_msgs/TransformStamped"],
    ),
    (
        "nav_msgs/Odometry",
        "std_msgs/Header header\nstring child_frame_id\n\
         geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
        &[
            "std_msgs/Header",
            "geometry_msgs/PoseWithCovariance",
            "geometry_msgs/TwistWithCovariance",
        ],
    ),
    (
        "sensor_msgs/LaserScan",
        "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n\
         float32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\n\
         float32[] ranges\nfloat32[] intensities\n",
        &["std_msgs/Header"],
    ),
    (
        "sensor_msgs/CompressedImage",
        "std_msgs/Header header\nstring format\nuint8[] data\n",
        &["std_msgs/Header"],
    ),
    ("visualization_msgs/UVCoordinate", "float32 u\nfloat32 v\n", &[]),
    ("visualization_msgs/MeshFile", "string filename\nuint8[] data\n", &[]),
    (
        "visualization_msgs/Marker",
        "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\n\
         int32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\n\
         int32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\n\
         int32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n\
         std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n\
         geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n\
         builtin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\n\
         std_msgs/ColorRGBA[] colors\nstring texture_resource\n\
         sensor_msgs/CompressedImage texture\nvisualization_msgs/UVCoordinate[] uv_coordinates\n\
         string text\nstring mesh_resource\nvisualization_msgs/MeshFile mesh_file\n\
         bool mesh_use_embedded_materials\n",
        &[
            "std_msgs/Header",
            "geometry_msgs/Pose",
            "geometry_msgs/Vector3",
            "std_msgs/ColorRGBA",
            "builtin_interfaces/Duration",
            "geometry_msgs/Point",
            "sensor_msgs/CompressedImage",
            "visualization_msgs/UVCoordinate",
            "visualization_msgs/MeshFile",
        ],
    ),
    (
        "visualization_msgs/MarkerArray",
        "visualization_msgs/Marker[] markers\n",
        &["visualization_msgs/Marker"],
    ),
];

/// The separator line between concatenated definitions.
pub const SEPARATOR: &str =
    "================================================================================";

fn definition(name: &str) -> Option<(&'static str, &'static [&'static str])> {
    DEFINITIONS.iter().find(|(n, _, _)| *n == name).map(|&(_, d, deps)| (d, deps))
}

/// The `ros2msg` schema text of `pkg/Type`: its definition, then every (transitive)
/// dependency once, each after a [`SEPARATOR`] line and `MSG: pkg/Type`.
pub fn schema_text(name: &str) -> Option<String> {
    let (main, _) = definition(name)?;
    let mut order: Vec<&str> = Vec::new();
    fn visit(n: &str, order: &mut Vec<&'static str>) {
        if let Some((_, deps)) = definition(n) {
            for d in deps {
                if !order.contains(d) {
                    if let Some(&(name, _, _)) = DEFINITIONS.iter().find(|(x, _, _)| x == d) {
                        order.push(name);
                    }
                    visit(d, order);
                }
            }
        }
    }
    visit(name, &mut order);
    let mut text = main.to_string();
    for d in order {
        let (def, _) = definition(d)?;
        text.push_str(&format!("{SEPARATOR}\nMSG: {d}\n{def}"));
    }
    Some(text)
}

/// The ROS 2 type name of `pkg/Type`: `pkg/msg/Type`.
pub fn ros2_name(name: &str) -> String {
    match name.split_once('/') {
        Some((pkg, ty)) => format!("{pkg}/msg/{ty}"),
        None => name.to_string(),
    }
}
