use super::bag::{
    BagWriter, LASER_SCAN_MD5, ODOMETRY_MD5, encode_laser_scan_ros1, encode_odometry_ros1,
    laser_scan_definition,
};
use super::cdr::DecodeError;
use super::detect::{AnyDetector, DetectorChoice, run_detection, write_csv};
use super::import::{Container, import_bytes};
use super::mcap::{export_recording, write_detections_mcap};
use super::msgs::{
    Time, decode_laser_scan, decode_odometry, encode_laser_scan, encode_odometry, schema_text,
};
use super::write_atomically;
use crate::generate::{Recording, write_recording};
use scanbench_sim::scenario::recipe::{Overrides, Recipe};
use scanbench_types::{LaserScan, Odometry, Pose2, Twist2};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("scanbench-ros-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 5-frame `corridor_eval` recording and its MCAP export, made once.
fn fixture() -> &'static (Recording, Vec<u8>) {
    static F: OnceLock<(Recording, Vec<u8>)> = OnceLock::new();
    F.get_or_init(|| {
        let recipe = Recipe::builtin("corridor_eval").unwrap();
        let overrides = Overrides { recordings: None, frames_per_recording: Some(5) };
        let scenario = recipe.scenario(0, 1, overrides).unwrap();
        let dir = temp_dir("fixture");
        write_recording(&scenario, "ros", 1, &dir, || {}).unwrap();
        let rec = Recording::load(&dir).unwrap();
        let out = dir.join("rec.mcap");
        export_recording(&rec, &out).unwrap();
        let bytes = std::fs::read(&out).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        (rec, bytes)
    })
}

fn two_beam_scan() -> LaserScan {
    LaserScan {
        stamp_s: 1.000_000_002,
        frame_id: "laser".into(),
        angle_min: -0.5,
        angle_max: 0.5,
        angle_increment: 1.0,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.02,
        range_max: 5.6,
        ranges: vec![1.5, f32::INFINITY],
        intensities: vec![],
    }
}

#[test]
fn cdr_laser_scan_matches_hand_computed_bytes() {
    let scan = two_beam_scan();
    let bytes = encode_laser_scan(&scan, Time { sec: 1, nanosec: 2 });
    let mut want: Vec<u8> = vec![0x00, 0x01, 0x00, 0x00]; // CDR_LE encapsulation
    want.extend([1, 0, 0, 0]); // stamp.sec           payload offset 0
    want.extend([2, 0, 0, 0]); // stamp.nanosec       4
    want.extend([6, 0, 0, 0]); // frame_id length     8 (5 chars + NUL)
    want.extend(b"laser\0"); //                       12..18
    want.extend([0, 0]); // padding to 4               18..20
    for v in [-0.5f32, 0.5, 1.0, 0.0, 0.1, 0.02, 5.6] {
        want.extend(v.to_le_bytes()); //              20..48
    }
    want.extend([2, 0, 0, 0]); // ranges length       48
    want.extend([0x00, 0x00, 0xc0, 0x3f]); // 1.5     52
    want.extend([0x00, 0x00, 0x80, 0x7f]); // +inf    56
    want.extend([0, 0, 0, 0]); // intensities length  60
    assert_eq!(bytes, want);
    let (header, back) = decode_laser_scan(&bytes).unwrap();
    assert_eq!(header.stamp, Time { sec: 1, nanosec: 2 });
    assert_eq!(back.ranges[1], f32::INFINITY);
    assert_eq!(back.angle_max, 0.5);
}

#[test]
fn cdr_odometry_aligns_float64_to_8_from_payload_start() {
    let odom = Odometry {
        stamp_s: 2.5,
        pose: Pose2::new(1.25, -2.0, 0.3),
        twist: Twist2 { vx_mps: 0.5, vy_mps: 0.0, wz_radps: -0.1 },
    };
    let bytes = encode_odometry(&odom, "odom", "base_link");
    let p = &bytes[4..];
    // time 0..8, "odom\0" len at 8, bytes 12..17, pad to 20, "base_link\0" len at 20, bytes
    // 24..34, pad to 40, position.x at 40.
    assert_eq!(&p[8..12], &5u32.to_le_bytes());
    assert_eq!(&p[12..17], b"odom\0");
    assert_eq!(&p[17..20], &[0, 0, 0]);
    assert_eq!(&p[20..24], &10u32.to_le_bytes());
    assert_eq!(&p[34..40], &[0; 6]);
    assert_eq!(&p[40..48], &1.25f64.to_le_bytes());
    // 7 + 36 + 6 + 36 float64 after offset 40.
    assert_eq!(p.len(), 40 + 85 * 8);
    let (h, child, back) = decode_odometry(&bytes).unwrap();
    assert_eq!((h.frame_id.as_str(), child.as_str()), ("odom", "base_link"));
    assert_eq!(back.pose.x_m, 1.25);
    assert!((back.pose.yaw_rad - 0.3).abs() < 1e-12);
    assert_eq!(back.twist, odom.twist);
}

#[test]
fn cdr_truncated_input_is_a_clear_error() {
    let bytes = encode_laser_scan(&two_beam_scan(), Time { sec: 1, nanosec: 2 });
    for cut in [0, 3, 10, 30, 55, bytes.len() - 1] {
        let err = decode_laser_scan(&bytes[..cut]).unwrap_err();
        assert!(matches!(err, DecodeError::Truncated { .. }), "cut {cut}: {err}");
        assert!(err.to_string().contains("truncated"), "{err}");
    }
    let mut big_endian = bytes.clone();
    big_endian[1] = 0x00;
    assert!(matches!(decode_laser_scan(&big_endian), Err(DecodeError::Encapsulation(_))));
}

#[test]
fn schemas_concatenate_dependencies_like_ros2_bag() {
    let s = schema_text("sensor_msgs/LaserScan").unwrap();
    assert!(s.starts_with("std_msgs/Header header\n"));
    let sep =
        "\n================================================================================\n";
    assert!(s.contains(&format!("{sep}MSG: std_msgs/Header\n")));
    assert!(s.contains(&format!("{sep}MSG: builtin_interfaces/Time\nint32 sec\n")));
    let m = schema_text("visualization_msgs/MarkerArray").unwrap();
    for dep in ["visualization_msgs/Marker", "geometry_msgs/Pose", "sensor_msgs/CompressedImage"] {
        assert_eq!(m.matches(&format!("MSG: {dep}\n")).count(), 1, "{dep} once");
    }
}

#[test]
fn mcap_round_trip_gives_identical_scans_and_odometry() {
    let (rec, bytes) = fixture();
    let imp = import_bytes(bytes, "/scan", "/odom").unwrap();
    assert_eq!(imp.container, Container::Mcap);
    assert_eq!(imp.scans.len(), rec.frames.len());
    assert_eq!(imp.odometry.len(), rec.frames.len());
    for t in ["/scan", "/odom", "/tf", "/ground_truth/people"] {
        assert!(imp.topics.contains_key(t), "{t} missing: {:?}", imp.topics);
    }
    assert_eq!(imp.topics["/tf"], "tf2_msgs/msg/TFMessage");
    let mut infinities = 0;
    for (f, (scan, odom)) in rec.frames.iter().zip(imp.scans.iter().zip(&imp.odometry)) {
        let s = &f.robot.scan;
        assert_eq!(scan.frame_id, s.frame_id);
        assert!((scan.stamp_s - s.stamp_s).abs() <= 1e-9);
        for (a, b) in [
            (scan.angle_min, s.angle_min),
            (scan.angle_max, s.angle_max),
            (scan.angle_increment, s.angle_increment),
            (scan.time_increment, s.time_increment),
            (scan.scan_time, s.scan_time),
            (scan.range_min, s.range_min),
            (scan.range_max, s.range_max),
        ] {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        assert_eq!(scan.ranges.len(), s.ranges.len());
        for (a, b) in scan.ranges.iter().zip(&s.ranges) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        infinities += scan.ranges.iter().filter(|r| **r == f32::INFINITY).count();
        assert_eq!(scan.intensities, s.intensities);
        let o = &f.robot.odometry;
        assert_eq!((odom.pose.x_m, odom.pose.y_m), (o.pose.x_m, o.pose.y_m));
        assert!((odom.pose.yaw_rad - o.pose.yaw_rad).abs() < 1e-12);
        assert_eq!(odom.twist, o.twist);
        assert!((odom.stamp_s - o.stamp_s).abs() <= 1e-9);
    }
    assert!(infinities > 0, "the corridor scans should have no-return beams (+inf)");
}

fn sample_scans() -> Vec<LaserScan> {
    (0..3)
        .map(|k| {
            let mut s = two_beam_scan();
            s.stamp_s = 100.0 + 0.1 * k as f64;
            s.ranges = vec![1.0 + k as f32, f32::INFINITY, f32::NAN];
            s.intensities = vec![10.0, 0.0, 0.0];
            s
        })
        .collect()
}

fn sample_bag(compression: &str) -> Vec<u8> {
    let mut w = BagWriter::new().with_compression_label(compression);
    let scan = w.add_connection(
        "/scan",
        "sensor_msgs/LaserScan",
        LASER_SCAN_MD5,
        &laser_scan_definition(),
    );
    let odom = w.add_connection("/odom", "nav_msgs/Odometry", ODOMETRY_MD5, "");
    for (k, s) in sample_scans().iter().enumerate() {
        let t = Time::from_secs(s.stamp_s);
        w.write(scan, t.to_ns(), encode_laser_scan_ros1(s, k as u32, t));
        let o = Odometry {
            stamp_s: s.stamp_s,
            pose: Pose2::new(k as f64, 0.5, 0.1),
            twist: Twist2 { vx_mps: 0.2, vy_mps: 0.0, wz_radps: 0.05 },
        };
        w.write(odom, t.to_ns(), encode_odometry_ros1(&o, k as u32, "odom", "base_link"));
    }
    w.finish()
}

#[test]
fn ros1_bag_imports_to_the_written_scans() {
    let bytes = sample_bag("none");
    assert!(bytes.starts_with(b"#ROSBAG V2.0\n"));
    let imp = import_bytes(&bytes, "/scan", "/odom").unwrap();
    assert_eq!(imp.container, Container::Bag);
    let want = sample_scans();
    assert_eq!(imp.scans.len(), want.len());
    for (a, b) in imp.scans.iter().zip(&want) {
        assert!((a.stamp_s - b.stamp_s).abs() < 1e-6);
        assert_eq!(a.frame_id, b.frame_id);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.ranges), bits(&b.ranges));
        assert_eq!(a.intensities, b.intensities);
        assert_eq!(a.angle_increment, b.angle_increment);
    }
    assert_eq!(imp.odometry.len(), 3);
    assert_eq!(imp.odometry[2].pose.x_m, 2.0);
    assert!((imp.odometry[2].pose.yaw_rad - 0.1).abs() < 1e-12);
    assert_eq!(imp.odometry[2].twist.wz_radps, 0.05);
}

#[test]
fn ros1_bag_with_compressed_chunk_is_refused_clearly() {
    for c in ["bz2", "lz4"] {
        let err = import_bytes(&sample_bag(c), "/scan", "/odom").unwrap_err();
        let msg = format!("{err:#}");
        assert!(msg.contains(&format!("unsupported compression `{c}`")), "{msg}");
    }
}

#[test]
fn missing_topic_lists_the_topics_present() {
    let (_, mcap) = fixture();
    let msg = format!("{:#}", import_bytes(mcap, "/front_scan", "/odom").unwrap_err());
    assert!(msg.contains("no topic /front_scan"), "{msg}");
    assert!(msg.contains("/scan (sensor_msgs/msg/LaserScan)"), "{msg}");
    assert!(msg.contains("/tf (tf2_msgs/msg/TFMessage)"), "{msg}");
    let msg =
        format!("{:#}", import_bytes(&sample_bag("none"), "/front_scan", "/odom").unwrap_err());
    assert!(
        msg.contains("/scan (sensor_msgs/LaserScan), /odom (nav_msgs/Odometry)")
            || msg.contains("/odom (nav_msgs/Odometry), /scan (sensor_msgs/LaserScan)"),
        "{msg}"
    );
}

#[test]
fn topic_of_another_type_names_the_actual_type() {
    let (_, mcap) = fixture();
    let msg = format!("{:#}", import_bytes(mcap, "/odom", "/odom").unwrap_err());
    assert!(
        msg.contains("topic /odom carries nav_msgs/msg/Odometry, not sensor_msgs/msg/LaserScan"),
        "{msg}"
    );
    let msg = format!("{:#}", import_bytes(&sample_bag("none"), "/odom", "/odom").unwrap_err());
    assert!(msg.contains("carries nav_msgs/Odometry"), "{msg}");
}

#[test]
fn truncated_files_are_clear_errors() {
    let (_, mcap) = fixture();
    for cut in [9, 100, mcap.len() / 2, mcap.len() - 10] {
        let err = import_bytes(&mcap[..cut], "/scan", "/odom").unwrap_err();
        let msg = format!("{err:#}");
        assert!(msg.contains("MCAP"), "cut {cut}: {msg}");
    }
    let bag = sample_bag("none");
    for cut in [20, 4200, bag.len() / 2, bag.len() - 3] {
        let msg = format!("{:#}", import_bytes(&bag[..cut], "/scan", "/odom").unwrap_err());
        assert!(msg.contains("truncated"), "cut {cut}: {msg}");
    }
}

#[test]
fn garbage_files_are_clear_errors() {
    let garbage: Vec<u8> =
        (0..4096u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
    let msg = format!("{:#}", import_bytes(&garbage, "/scan", "/odom").unwrap_err());
    assert!(msg.contains("neither an MCAP file nor a ROS 1 bag"), "{msg}");
    let msg = format!("{:#}", import_bytes(b"#ROSBAG V1.2\nxxxx", "/scan", "/odom").unwrap_err());
    assert!(msg.contains("unsupported bag version"), "{msg}");
    // Right magic, garbage after it.
    let mut m = ::mcap::MAGIC.to_vec();
    m.extend(&garbage);
    assert!(import_bytes(&m, "/scan", "/odom").is_err());
    let mut b = b"#ROSBAG V2.0\n".to_vec();
    b.extend(&garbage);
    assert!(import_bytes(&b, "/scan", "/odom").is_err());
}

#[test]
fn failed_writes_leave_nothing_behind() {
    let dir = temp_dir("atomic");
    let out = dir.join("out.mcap");
    let r: anyhow::Result<()> = write_atomically(&out, |w| {
        use std::io::Write as _;
        w.write_all(b"half a file")?;
        anyhow::bail!("simulated failure")
    });
    assert!(format!("{:#}", r.unwrap_err()).contains("simulated failure"));
    assert!(!out.exists());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "temporary file left behind");
    std::fs::remove_dir_all(&dir).ok();
}

fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path).unwrap().lines().map(str::to_string).collect()
}

#[test]
fn detection_on_an_imported_recording_writes_csv_and_mcap() {
    let (_, mcap) = fixture();
    let imp = import_bytes(mcap, "/scan", "/odom").unwrap();
    let mut det = AnyDetector::new(DetectorChoice::Baseline, Path::new("/nonexistent")).unwrap();
    let frames =
        run_detection(&mut det, &imp.scans, &imp.scan_log_ns, &imp.odometry, Pose2::IDENTITY)
            .unwrap();
    assert_eq!(frames.len(), imp.scans.len());
    let dir = temp_dir("detect");
    write_csv(&frames, &dir).unwrap();
    let d = lines(&dir.join("detections.csv"));
    assert_eq!(d[0], "frame,time_s,id,x_m,y_m,score");
    assert_eq!(d.len() - 1, frames.iter().map(|f| f.detections.len()).sum::<usize>());
    assert_eq!(
        lines(&dir.join("tracks.csv"))[0],
        "frame,time_s,id,x_m,y_m,vx_mps,vy_mps,x_odom_m,y_odom_m"
    );
    let out = dir.join("det.mcap");
    write_detections_mcap(&frames, &out).unwrap();
    let back = import_bytes(&std::fs::read(&out).unwrap(), "/scan", "/odom").unwrap();
    assert_eq!(back.scans.len(), imp.scans.len());
    for (a, b) in back.scans.iter().zip(&imp.scans) {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.ranges), bits(&b.ranges));
        assert_eq!(a.stamp_s, b.stamp_s);
    }
    assert_eq!(back.topics["/tracks"], "visualization_msgs/msg/MarkerArray");
    std::fs::remove_dir_all(&dir).ok();
    // Stamps out of order (receive order in a bag) do not stop the tracker.
    let mut shuffled = imp.scans.clone();
    shuffled.swap(1, 2);
    let n = run_detection(&mut det, &shuffled, &[], &[], Pose2::IDENTITY).unwrap().len();
    assert_eq!(n, shuffled.len());
    let err = AnyDetector::new(DetectorChoice::PublishedPetra, Path::new("/nonexistent"));
    assert!(format!("{:#}", err.err().unwrap()).contains("not found"));
}

/// URG-like scans (682 beams) from a laser at `(x, 0)` heading +x of a standing person's two
/// legs at world `(3, ±0.12)`, radius 6 cm, for `x` = 0, 0.1, … (the robot drives 0.1 m a scan).
fn driving_past_a_person(frames: usize) -> (Vec<LaserScan>, Vec<Odometry>) {
    let legs = [(3.0, 0.12), (3.0, -0.12)];
    let (mut scans, mut odom) = (Vec::new(), Vec::new());
    for k in 0..frames {
        let x0 = 0.1 * k as f64;
        let n = 682;
        let (a0, inc) = (-2.086_214_f32, 0.006_136_f32);
        let ranges = (0..n)
            .map(|i| {
                let a = f64::from(a0 + inc * i as f32);
                let (dx, dy) = (a.cos(), a.sin());
                let mut best = f64::INFINITY;
                for (cx, cy) in legs {
                    let (ox, oy) = (cx - x0, cy);
                    let b = ox * dx + oy * dy;
                    let disc = b * b - (ox * ox + oy * oy - 0.06 * 0.06);
                    if disc >= 0.0 && b - disc.sqrt() > 0.0 {
                        best = best.min(b - disc.sqrt());
                    }
                }
                best as f32
            })
            .collect();
        let stamp_s = 0.1 * k as f64;
        scans.push(LaserScan {
            stamp_s,
            frame_id: "laser".into(),
            angle_min: a0,
            angle_max: a0 + inc * (n - 1) as f32,
            angle_increment: inc,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.02,
            range_max: 5.6,
            ranges,
            intensities: vec![],
        });
        odom.push(Odometry {
            stamp_s,
            pose: Pose2::new(x0, 0.0, 0.0),
            twist: Twist2 { vx_mps: 1.0, vy_mps: 0.0, wz_radps: 0.0 },
        });
    }
    (scans, odom)
}

#[test]
fn with_odometry_a_driving_robot_tracks_a_standing_person_in_place() {
    let (scans, odom) = driving_past_a_person(12);
    let mut det = AnyDetector::new(DetectorChoice::Baseline, Path::new("/nonexistent")).unwrap();
    let frames = run_detection(&mut det, &scans, &[], &odom, Pose2::IDENTITY).unwrap();
    let last = frames.last().unwrap();
    assert!(!last.detections.is_empty(), "the person is detected");
    // Laser frame: the person is 3 - 1.1 m ahead in the last scan.
    let d = &last.detections[0];
    assert!((d.x_m - 1.9).abs() < 0.1 && d.y_m.abs() < 0.1, "{d:?}");
    // The tracker ran in odom: the person's track stands at (3, 0), nearly still.
    let t = last.tracks_odom.iter().find(|t| (t.x_m - 3.0).abs() < 0.15).expect("track at 3 m");
    assert!(t.y_m.abs() < 0.1 && t.vx_mps.abs() < 0.3, "{t:?}");
    // and the same track, mapped into the last laser frame, is where the person is.
    let tl = last.tracks.iter().find(|l| l.id == t.id).unwrap();
    assert!((tl.x_m - 1.9).abs() < 0.15, "{tl:?}");
    // Without odometry the same track runs towards the robot at the robot's speed.
    let frames = run_detection(&mut det, &scans, &[], &[], Pose2::IDENTITY).unwrap();
    let last = frames.last().unwrap();
    let t = last.tracks_odom.iter().find(|t| (t.x_m - 1.9).abs() < 0.15).expect("laser track");
    assert!(t.vx_mps < -0.5, "{t:?}");
    let unordered = [odom[1], odom[0]];
    let err = run_detection(&mut det, &scans, &[], &unordered, Pose2::IDENTITY).unwrap_err();
    assert!(err.to_string().contains("not in order"), "{err}");
}

#[test]
fn laser_poses_come_from_the_nearest_odometry() {
    use super::detect::laser_in_odom_at;
    let o = |t: f64, x: f64| Odometry {
        stamp_s: t,
        pose: Pose2::new(x, 0.0, std::f64::consts::FRAC_PI_2),
        twist: Twist2::default(),
    };
    let odom = [o(0.0, 0.0), o(1.0, 10.0), o(2.0, 20.0)];
    let mount = Pose2::new(0.5, 0.0, 0.0);
    assert_eq!(laser_in_odom_at(&[], 1.0, mount), None);
    let at = |t| laser_in_odom_at(&odom, t, mount).unwrap();
    assert!((at(1.4).x_m - 10.0).abs() < 1e-12 && (at(1.4).y_m - 0.5).abs() < 1e-12);
    assert!((at(1.6).x_m - 20.0).abs() < 1e-12);
    assert!((at(-5.0).x_m - 0.0).abs() < 1e-12 && (at(9.0).x_m - 20.0).abs() < 1e-12);
}

#[test]
fn poses_parse_or_say_why_not() {
    use crate::cli::scan::parse_pose;
    assert_eq!(parse_pose("0.1,-0.2,1.5"), Ok(Pose2::new(0.1, -0.2, 1.5)));
    assert!(parse_pose("1,2").unwrap_err().contains("x_m,y_m,yaw_rad"));
    assert!(parse_pose("1,2,nan").unwrap_err().contains("finite"));
    assert!(parse_pose("1,a,2").unwrap_err().contains("`a`"));
}

#[test]
fn commands_on_bad_input_write_nothing() {
    use crate::cli::ros::{DetectArgs, ExportMcapArgs, run_detect, run_export};
    let dir = temp_dir("cli");
    let garbage = dir.join("garbage.bag");
    std::fs::write(&garbage, b"#ROSBAG V2.0\n\x10\x00\x00\x00short").unwrap();
    let out = dir.join("out");
    let args = |bag: PathBuf, topic: &str| DetectArgs {
        bag,
        topic: topic.into(),
        odom_topic: "/odom".into(),
        laser_in_base: Pose2::IDENTITY,
        detector: DetectorChoice::Baseline,
        petra_models: None,
        out: out.clone(),
        mcap: Some(dir.join("det.mcap")),
    };
    let msg = format!("{:#}", run_detect(args(garbage.clone(), "/scan")).unwrap_err());
    assert!(msg.contains("garbage.bag") && msg.contains("truncated"), "{msg}");
    let (_, mcap) = fixture();
    let good = dir.join("good.mcap");
    std::fs::write(&good, mcap).unwrap();
    let msg = format!("{:#}", run_detect(args(good, "/tf")).unwrap_err());
    assert!(msg.contains("carries tf2_msgs/msg/TFMessage"), "{msg}");
    let bad_rec =
        ExportMcapArgs { recording: dir.join("no_such_recording"), out: dir.join("x.mcap") };
    assert!(run_export(bad_rec).is_err());
    let mut left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    left.sort();
    assert_eq!(left, ["garbage.bag", "good.mcap"], "outputs or temporary files left behind");
    std::fs::remove_dir_all(&dir).ok();
}
