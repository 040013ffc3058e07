//! `scanbench scan` / `scanbench render` behaviour through the library entry points.

use scanbench::cli::render::{self, RenderArgs};
use scanbench::cli::scan::{CasterChoice, ScanArgs, Setup, SetupArgs, parse_pose, to_json};
use scanbench_types::HitKind;

fn setup_args(scene: &str) -> SetupArgs {
    SetupArgs {
        scene: scene.to_string(),
        sensor: None,
        mount: None,
        pose: None,
        sensor_mount: None,
        seed: 0,
        no_noise: false,
        caster: CasterChoice::Rapier,
    }
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("scanbench-world-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn pose_argument_parses_and_rejects_garbage() {
    let p = parse_pose("1.5,-2,0.25").unwrap();
    assert_eq!((p.x_m, p.y_m, p.yaw_rad), (1.5, -2.0, 0.25));
    assert!(parse_pose("1,2").is_err());
    assert!(parse_pose("1,2,x").is_err());
    assert!(parse_pose("nan,2,0").is_err());
}

#[test]
fn setup_uses_the_mounts_and_rejects_unknown_names() {
    let s = Setup::new(&setup_args("leon_home_apartment")).unwrap();
    assert_eq!(s.lidar.config().name, "urg-04lx");
    assert_eq!(s.lidar.config().height_m, 0.2);
    // The front_laser mount sits 12 cm ahead of base_link.
    assert!(
        (s.sensor_in_world.translation().dist(s.robot_in_world.translation()) - 0.12).abs() < 1e-12
    );
    let mut a = setup_args("emaro_lab");
    a.sensor = Some("s3000".into());
    let s = Setup::new(&a).unwrap();
    assert_eq!(s.lidar.config().height_m, 0.06, "the pallet_laser mount");
    let mut a = setup_args("leon_home_apartment");
    a.mount = Some("garage".into());
    let e = Setup::new(&a).err().unwrap().to_string();
    assert!(e.contains("garage") && e.contains("kitchen"), "{e}");
    let e = Setup::new(&setup_args("atlantis")).err().unwrap().to_string();
    assert!(e.contains("atlantis"), "{e}");
    let mut a = setup_args("leon_home_apartment");
    a.sensor = Some("lidar-9000".into());
    assert!(Setup::new(&a).is_err());
}

#[test]
fn rapier_and_fast_casters_agree_on_a_builtin_scan() {
    let mut a = setup_args("leon_home_apartment");
    a.no_noise = true;
    let mut s = Setup::new(&a).unwrap();
    let (_, rapier) = s.scan(CasterChoice::Rapier, 0, 0.0);
    let (_, fast) = s.scan(CasterChoice::Fast, 0, 0.0);
    let mut same_label = 0;
    for (r, f) in rapier.beams.iter().zip(&fast.beams) {
        if r.hit == f.hit {
            same_label += 1;
            assert!(
                (r.range_m - f.range_m).abs() < 1e-4 || r.range_m == f.range_m,
                "{r:?} vs {f:?}"
            );
        }
    }
    assert!(same_label * 100 >= 97 * rapier.beams.len(), "{same_label}");
    assert!(rapier.beams.iter().any(|b| b.hit == HitKind::Furniture));
}

#[test]
fn scan_writes_json_and_csv_with_rep117_specials() {
    let mut a = setup_args("leon_home_corridor");
    a.mount = Some("x4_5".into());
    let mut s = Setup::new(&a).unwrap();
    let (scan, truth) = s.scan(CasterChoice::Rapier, 0, 0.0);
    let doc = to_json(&s, &a, &scan, &truth);
    let ranges = doc["scan"]["ranges"].as_array().unwrap();
    assert_eq!(ranges.len(), 682);
    // Down the corridor nothing is within 5.6 m: "inf", never JSON null.
    assert!(ranges.iter().any(|r| r == "inf"));
    assert!(ranges.iter().all(|r| r.is_number() || r.is_string()));
    assert_eq!(doc["truth"].as_array().unwrap().len(), 682);

    let csv_path = tmp("corridor.csv");
    let args = ScanArgs { setup: a.clone(), stamp_s: 0.0, out: Some(csv_path.clone()) };
    scanbench::cli::scan::run(args).unwrap();
    let text = std::fs::read_to_string(&csv_path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "beam,angle_rad,range_m,intensity,exact_range_m,hit,id");
    assert_eq!(lines.count(), 682);
    assert!(text.contains(",inf,,inf,nothing,"));
    let bad = ScanArgs { setup: a, stamp_s: 0.0, out: Some(tmp("scan.txt")) };
    assert!(scanbench::cli::scan::run(bad).is_err());
}

#[test]
fn render_writes_a_png() {
    let out = tmp("apartment.png");
    let args = RenderArgs {
        setup: setup_args("leon_home_apartment"),
        out: Some(out.clone()),
        px_per_m: Some(30.0),
        no_scan: false,
        recording: Default::default(),
    };
    render::run(args).unwrap();
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}
